//! The progress bar of a simulated run, on stderr.

use indicatif::{ProgressBar, ProgressStyle};

/// A bar over `len_s` simulated seconds, labelled `message`; the caller
/// moves it with `set_position` and clears it with `finish_and_clear`.
pub fn progress_bar(len_s: u64, message: impl Into<std::borrow::Cow<'static, str>>) -> ProgressBar {
    let bar = ProgressBar::new(len_s);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} {msg} [{bar:40}] {pos}/{len} s simulated ({elapsed})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar.set_message(message);
    bar
}
