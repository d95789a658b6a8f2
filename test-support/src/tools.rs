//! Peer programs on `PATH`, and the one rule for a missing one.

use std::path::PathBuf;

/// Set to `1` by the test command once it has installed every peer: from
/// then on a missing peer is a failure, not a skip.
pub const REQUIRE_TOOLS_ENV: &str = "VRBRIDGE_REQUIRE_TOOLS";

/// Whether a missing peer fails the test (see [`REQUIRE_TOOLS_ENV`]).
pub fn tools_required() -> bool {
    std::env::var(REQUIRE_TOOLS_ENV).is_ok_and(|v| v == "1")
}

/// Where `name` is: `PATH`, then the sbin folders Debian puts daemons in
/// (mosquitto, gpsd) that a non-root `PATH` often lacks.
pub fn tool(name: &str) -> Option<PathBuf> {
    let path = std::env::var("PATH").unwrap_or_default();
    let found = path
        .split(':')
        .filter(|dir| !dir.is_empty())
        .chain(["/usr/sbin", "/usr/local/sbin", "/sbin"])
        .map(|dir| PathBuf::from(dir).join(name))
        .find(|candidate| candidate.is_file());
    found
}

/// `name`'s path; or, when it is missing, a failure where the peers are
/// required and a `SKIPPED:` line (and `None`) elsewhere. `package` names
/// the Debian package that provides it.
pub fn require_tool(test: &str, name: &str, package: &str) -> Option<PathBuf> {
    if let Some(found) = tool(name) {
        return Some(found);
    }
    let why =
        format!("{name} not installed (Debian package {package}; scripts/test.sh installs it)");
    if tools_required() {
        panic!("{test}: {why}");
    }
    skip(test, &why);
    None
}

/// The one visible line of a test that cannot run here for a reason no
/// package fixes (no CAN interface, capturing needs root).
pub fn skip(test: &str, why: &str) {
    eprintln!("SKIPPED: {test}: {why}");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_a_program_every_machine_has() {
        let sh = tool("sh").expect("sh is on every PATH");
        assert!(sh.is_file());
    }

    #[test]
    fn a_missing_program_is_none() {
        assert_eq!(tool("vrbridge-no-such-tool"), None);
    }
}
