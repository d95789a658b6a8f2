//! The car model's GPS receiver as NMEA text: what the vehicle tests feed
//! the head unit from a file, a serial port or gpsfake.

use car::config::Config;
use car::plant::Plant;

/// The shipped head-unit config (`vehicle/examples/mcity.toml`).
pub const MCITY: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../vehicle/examples/mcity.toml"
);

/// A receiver epoch's first timestamp in the NMEA drives: 2023-12-14
/// 15:00:00 UTC, Unix ms.
pub const T0_MS: i64 = 1_702_566_000_000;

/// Sentence order within one receiver epoch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Order {
    /// The car model's: GGA, RMC, VTG.
    GgaRmcVtg,
    /// A u-blox receiver's default: RMC, VTG, GGA (the epoch ends without
    /// a course).
    RmcVtgGga,
}

/// `epochs` epochs at 10 Hz (from [`T0_MS`]) of the car model cruising at
/// `speed_mps` from `start_m` along the Mcity route of [`MCITY`].
pub fn drive_nmea(start_m: f64, speed_mps: f64, epochs: i64, order: Order) -> String {
    let text = std::fs::read_to_string(MCITY).expect("the shipped mcity.toml");
    let config = Config::parse(&text).expect("the shipped mcity.toml parses");
    let route = config.route().expect("its route");
    let mut plant = Plant::new(config.plant, start_m, speed_mps);
    let mut out = String::new();
    for k in 0..epochs {
        let [gga, rmc, vtg] = plant.nmea(&route, T0_MS + k * 100);
        let epoch = match order {
            Order::GgaRmcVtg => [gga, rmc, vtg],
            Order::RmcVtgGga => [rmc, vtg, gga],
        };
        out.push_str(&epoch.concat());
        // 10 Hz fixes, the plant stepped at the head unit's 50 Hz.
        for _ in 0..5 {
            plant.step(speed_mps, 0.02);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_epoch_is_three_sentences_in_the_order_asked() {
        let text = drive_nmea(20.0, 10.0, 1, Order::RmcVtgGga);
        let kinds: Vec<&str> = text.lines().map(|l| &l[3..6]).collect();
        assert_eq!(kinds, ["RMC", "VTG", "GGA"]);
    }
}
