//! One logging set-up for every subcommand: `--log LEVEL` (a global flag)
//! to stderr, with the MQTT libraries kept quieter than our own lines.

use anyhow::Context as _;
use tracing::level_filters::LevelFilter;

/// Installs the subscriber at `level` (`error`, `warn`, `info`, `debug` or
/// `trace`). A second call keeps the first subscriber.
pub(crate) fn init(level: &str) -> anyhow::Result<()> {
    use tracing_subscriber::prelude::*;
    let level: tracing::Level = level
        .parse()
        .with_context(|| format!("--log {level}: expected error, warn, info, debug or trace"))?;
    let level = LevelFilter::from_level(level);
    let capped = |cap: LevelFilter| level.min(cap);
    // rumqttc is chatty at info. rumqttd's connection handling logs every
    // client that goes away (and the embedded broker's own readiness probe)
    // as an error: off; the rest of it keeps its warnings.
    let filter = tracing_subscriber::filter::Targets::new()
        .with_default(level)
        .with_target("rumqttc", capped(LevelFilter::WARN))
        .with_target("rumqttd", capped(LevelFilter::WARN))
        .with_target("rumqttd::server", LevelFilter::OFF);
    let _ = tracing_subscriber::registry()
        .with(
            tracing_subscriber::fmt::layer()
                .with_writer(std::io::stderr)
                .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr())),
        )
        .with(filter)
        .try_init();
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn an_unknown_level_names_the_flag_and_the_choices() {
        let err = super::init("loud").unwrap_err().to_string();
        assert!(err.contains("--log loud") && err.contains("debug"), "{err}");
    }
}
