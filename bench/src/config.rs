//! The bench config file (`bench.toml`): which traffic, how long, where the
//! car starts, and the head unit's tuning (the `vehicle` crate's own types).

use ::car::head_unit::ControlParams;
use ::car::plant::PlantConfig;
use ::car::safety::SafetyConfig;
use serde::Deserialize;
use std::path::PathBuf;

/// The whole file; every field has a default.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(crate) struct BenchConfig {
    /// Scenario file of the built-in simulator; the Mcity corridor when unset.
    pub scenario: Option<PathBuf>,
    /// Seed of the virtual traffic (both runs use the same one).
    pub seed: Option<u64>,
    /// Simulated seconds of traffic before the car starts.
    pub warmup_s: f64,
    /// Longest a run lasts after the warm-up, simulated seconds (it ends
    /// earlier when the car reaches the end of the route).
    pub duration_s: f64,
    /// UTC of simulation time 0, ms since the Unix epoch.
    pub epoch_unix_ms: i64,
    /// MQTT topic prefix.
    pub mqtt_prefix: String,
    /// Longest wait for one hop's messages of a step on the virtual clock,
    /// milliseconds of wall time: a lost message must not stall the run.
    pub hop_timeout_ms: u64,
    /// Control cycles of the head unit per simulator step.
    pub control_cycles_per_step: u32,
    /// WGS84 origin of the simulator's local metres.
    pub origin: OriginSection,
    /// Where the car starts.
    pub car: CarSection,
    /// The head unit's controller tuning (as in the vehicle's config).
    pub control: ControlParams,
    /// Its safety layer.
    pub safety: SafetyConfig,
    /// The car model.
    pub plant: PlantConfig,
}

/// `[origin]`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(crate) struct OriginSection {
    /// Latitude of local (0, 0), degrees.
    pub latitude_deg: f64,
    /// Longitude of local (0, 0), degrees.
    pub longitude_deg: f64,
    /// Height of the local plane, metres.
    pub height_m: f64,
}

impl Default for OriginSection {
    fn default() -> Self {
        OriginSection {
            latitude_deg: 42.2995,
            longitude_deg: -83.6985,
            height_m: 250.0,
        }
    }
}

/// `[car]`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(crate) struct CarSection {
    /// Start along the test route, metres.
    pub start_m: f64,
    /// Start speed, m/s.
    pub start_speed_mps: f64,
}

impl Default for CarSection {
    fn default() -> Self {
        CarSection {
            start_m: 0.0,
            start_speed_mps: 12.0,
        }
    }
}

/// The bridge's virtual vehicles' TemporaryIDs start with this byte (within the
/// reserved range [`j2735::VIRTUAL_ID_PREFIXES`], which the car's must not be in).
pub(crate) const VIRTUAL_ID_PREFIX: u8 = 0x56;

impl Default for BenchConfig {
    fn default() -> Self {
        let control = ControlParams {
            temporary_id: [0xCA, 0xFE, 0x00, 0x01],
            ..ControlParams::default()
        };
        BenchConfig {
            scenario: None,
            seed: None,
            warmup_s: 60.0,
            duration_s: 240.0,
            epoch_unix_ms: 1_704_067_200_000,
            mqtt_prefix: "vrbridge".into(),
            hop_timeout_ms: 200,
            control_cycles_per_step: 5,
            origin: OriginSection::default(),
            car: CarSection::default(),
            control,
            safety: SafetyConfig::default(),
            plant: PlantConfig::default(),
        }
    }
}

/// The shipped `bench.toml`, the defaults of a run without `--config`.
pub(crate) const BENCH_TOML: &str = include_str!("../../bench.toml");

impl BenchConfig {
    /// The shipped config.
    pub(crate) fn builtin() -> anyhow::Result<BenchConfig> {
        BenchConfig::parse(BENCH_TOML)
    }

    /// Parses and checks a config text.
    pub(crate) fn parse(text: &str) -> anyhow::Result<BenchConfig> {
        let config: BenchConfig = toml::from_str(text)?;
        config.check()?;
        Ok(config)
    }

    /// Checks the values a run relies on.
    pub(crate) fn check(&self) -> anyhow::Result<()> {
        let finite_non_negative = |x: f64| x.is_finite() && x >= 0.0;
        anyhow::ensure!(finite_non_negative(self.warmup_s), "warmup_s must be >= 0");
        anyhow::ensure!(
            self.duration_s.is_finite() && self.duration_s > 0.0,
            "duration_s must be > 0"
        );
        anyhow::ensure!(
            finite_non_negative(self.car.start_m) && finite_non_negative(self.car.start_speed_mps),
            "car.start_m and car.start_speed_mps must be >= 0"
        );
        anyhow::ensure!(
            (1..=100).contains(&self.control_cycles_per_step),
            "control_cycles_per_step must be within 1..=100"
        );
        anyhow::ensure!(
            !j2735::is_virtual_id(self.control.temporary_id),
            "control.temporary_id must not lie in {}, the range reserved for the virtual vehicles",
            j2735::virtual_id_range_text()
        );
        self.safety.check().map_err(|e| anyhow::anyhow!(e))?;
        self.control
            .lane
            .check()
            .map_err(|e| anyhow::anyhow!("control.lane: {e}"))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_config_parses() {
        let c = BenchConfig::builtin().unwrap();
        assert_eq!(c.control.temporary_id, [0xCA, 0xFE, 0, 1]);
        assert_eq!(c.warmup_s, 60.0);
    }

    #[test]
    fn a_car_id_with_the_virtual_prefix_is_refused() {
        let e = BenchConfig::parse("[control]\ntemporary_id = [0x56, 1, 2, 3]\n").unwrap_err();
        assert!(e.to_string().contains("0x56000000"), "{e}");
        let e = BenchConfig::parse("[control]\ntemporary_id = [0x59, 1, 2, 3]\n").unwrap_err();
        assert!(e.to_string().contains("0x59FFFFFF"), "{e}");
    }
}
