//! Why the bridge could not start or had to stop.

/// A bridge that could not start, or stopped on a fault of its own (never
/// on bad input from outside, which is counted and dropped).
///
/// Each message holds its cause in full and no variant exposes it as a
/// `source`: the CLI prints the whole chain, which would say it twice.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// The config file could not be read.
    #[error("reading config {path}: {error}")]
    ReadConfig {
        /// The file.
        path: String,
        /// Why.
        error: std::io::Error,
    },
    /// The config does not parse or makes no sense.
    #[error("config: {0}")]
    Config(String),
    /// The scenario could not be loaded.
    #[error("scenario: {0}")]
    Scenario(String),
    /// The simulator refused a step.
    #[error("simulator: {0}")]
    Simulator(sim_adapter::SimError),
    /// The simulator's backend process or connection is gone (SUMO killed,
    /// crashed or closed TraCI): the run cannot go on.
    #[error("the simulator backend {backend} died: {cause}")]
    SimulatorDied {
        /// Which backend: `SUMO`.
        backend: String,
        /// What was seen: the exit status, a closed connection.
        cause: String,
    },
    /// A transport could not be set up.
    #[error("transport: {0}")]
    Transport(transport::TransportError),
    /// A socket or file operation failed.
    #[error("{what}: {error}")]
    Io {
        /// What was being done.
        what: String,
        /// Why it failed.
        error: std::io::Error,
    },
}

impl From<sim_adapter::SimError> for BridgeError {
    fn from(e: sim_adapter::SimError) -> Self {
        BridgeError::of_step(e)
    }
}

impl From<transport::TransportError> for BridgeError {
    fn from(e: transport::TransportError) -> Self {
        BridgeError::Transport(e)
    }
}

impl BridgeError {
    /// A failed simulator step as the bridge reports it: the SUMO adapter
    /// passes a failing backend as an invalid input named `sumo` (the
    /// `Simulator` trait has no variant for it), which is a dead backend,
    /// not bad input.
    pub fn of_step(error: sim_adapter::SimError) -> BridgeError {
        match error {
            sim_adapter::SimError::InvalidInput {
                field: "sumo",
                reason,
            } => BridgeError::SimulatorDied {
                backend: "SUMO".into(),
                cause: reason,
            },
            other => BridgeError::Simulator(other),
        }
    }

    pub(crate) fn io(what: impl Into<String>) -> impl FnOnce(std::io::Error) -> BridgeError {
        let what = what.into();
        move |error| BridgeError::Io { what, error }
    }
}
