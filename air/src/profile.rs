//! What the channel does, and the three named channels of a rehearsal.

use serde::Serialize;
use std::time::Duration;

/// The longest delay or jitter accepted: beyond this a frame is no longer
/// late, it is gone, and the in-flight queue would hold seconds of traffic.
pub(crate) const MAX_DELAY: Duration = Duration::from_secs(10);

/// A channel's behaviour.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AirProfile {
    /// Every frame's base delay.
    pub delay: Duration,
    /// Uniform extra delay in `0..=jitter`, order kept.
    pub jitter: Duration,
    /// Mean fraction of frames lost (0 ≤ loss < 1).
    pub loss: f64,
    /// Mean length of a loss burst, frames (≥ 1; 1 = single losses, never
    /// two in a row).
    pub burst_frames: f64,
    /// Fraction of frames delivered twice.
    pub duplicate: f64,
    /// Fraction of frames that skip the delay, overtaking those in flight.
    pub reorder: f64,
}

/// The named channels of `vrbridge rehearse --profile`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ProfileName {
    /// A short link in the open: a few milliseconds, nothing lost.
    Clean,
    /// A link at range: 20 ms ± 10, 5 % lost in bursts of 3, rare copies
    /// and overtakes.
    Lossy,
    /// A link at the edge of coverage behind buildings: 50 ms ± 40, 20 %
    /// lost in bursts of 5.
    Harsh,
}

impl ProfileName {
    /// Every name, in order.
    pub const ALL: [ProfileName; 3] = [ProfileName::Clean, ProfileName::Lossy, ProfileName::Harsh];

    /// The name as the command line spells it.
    pub fn as_str(self) -> &'static str {
        match self {
            ProfileName::Clean => "clean",
            ProfileName::Lossy => "lossy",
            ProfileName::Harsh => "harsh",
        }
    }

    /// The channel it names.
    pub fn profile(self) -> AirProfile {
        let ms = Duration::from_millis;
        match self {
            ProfileName::Clean => AirProfile {
                delay: ms(2),
                jitter: ms(1),
                ..AirProfile::PERFECT
            },
            ProfileName::Lossy => AirProfile {
                delay: ms(20),
                jitter: ms(10),
                loss: 0.05,
                burst_frames: 3.0,
                duplicate: 0.01,
                reorder: 0.01,
            },
            ProfileName::Harsh => AirProfile {
                delay: ms(50),
                jitter: ms(40),
                loss: 0.20,
                burst_frames: 5.0,
                duplicate: 0.02,
                reorder: 0.02,
            },
        }
    }
}

impl std::str::FromStr for ProfileName {
    type Err = ProfileError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        ProfileName::ALL
            .into_iter()
            .find(|name| name.as_str() == text)
            .ok_or_else(|| ProfileError::UnknownName(text.to_string()))
    }
}

/// A channel value that cannot be.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProfileError {
    /// Not one of [`ProfileName::ALL`].
    #[error("unknown air profile `{0}` (clean, lossy or harsh)")]
    UnknownName(String),
    /// A probability outside its range.
    #[error("{field} = {value} is outside {range}")]
    Probability {
        /// Which one.
        field: &'static str,
        /// What was given.
        value: f64,
        /// What is allowed.
        range: &'static str,
    },
    /// A burst shorter than one frame.
    #[error("burst = {0} frames: a burst is at least 1 frame")]
    Burst(f64),
    /// A delay or jitter beyond [`MAX_DELAY`].
    #[error("{field} = {value:?} is longer than the 10 s an air link may hold a frame")]
    TooLong {
        /// Which one.
        field: &'static str,
        /// What was given.
        value: Duration,
    },
    /// Text that is not a probability (`5%`, `0.05`).
    #[error("`{0}` is not a probability (e.g. 5% or 0.05)")]
    NotAProbability(String),
    /// Text that is not a duration (`20ms`, `1.5s`, `500us`, `0`).
    #[error("`{0}` is not a duration (e.g. 20ms, 1.5s, 500us)")]
    NotADuration(String),
}

impl AirProfile {
    /// A channel that does nothing to the traffic.
    pub const PERFECT: AirProfile = AirProfile {
        delay: Duration::ZERO,
        jitter: Duration::ZERO,
        loss: 0.0,
        burst_frames: 1.0,
        duplicate: 0.0,
        reorder: 0.0,
    };

    /// Checks every value; the error names the first one out of range.
    pub fn validate(&self) -> Result<(), ProfileError> {
        let check = |field, value: f64, upper_open: bool| {
            let ok = value >= 0.0
                && if upper_open {
                    value < 1.0
                } else {
                    value <= 1.0
                };
            if ok {
                Ok(())
            } else {
                Err(ProfileError::Probability {
                    field,
                    value,
                    range: if upper_open {
                        "0 ≤ loss < 1"
                    } else {
                        "0 … 1"
                    },
                })
            }
        };
        check("loss", self.loss, true)?;
        check("duplicate", self.duplicate, false)?;
        check("reorder", self.reorder, false)?;
        if self.burst_frames.is_nan() || self.burst_frames < 1.0 {
            return Err(ProfileError::Burst(self.burst_frames));
        }
        for (field, value) in [("delay", self.delay), ("jitter", self.jitter)] {
            if value > MAX_DELAY {
                return Err(ProfileError::TooLong { field, value });
            }
        }
        Ok(())
    }
}

/// `5%` or `0.05` → 0.05.
pub fn parse_probability(text: &str) -> Result<f64, ProfileError> {
    let bad = || ProfileError::NotAProbability(text.to_string());
    let trimmed = text.trim();
    let value = match trimmed.strip_suffix('%') {
        Some(percent) => percent.trim().parse::<f64>().map_err(|_| bad())? / 100.0,
        None => trimmed.parse::<f64>().map_err(|_| bad())?,
    };
    if value.is_finite() {
        Ok(value)
    } else {
        Err(bad())
    }
}

/// `20ms`, `1.5s`, `500us` or `0` → a duration.
pub fn parse_duration(text: &str) -> Result<Duration, ProfileError> {
    let bad = || ProfileError::NotADuration(text.to_string());
    let trimmed = text.trim();
    if trimmed == "0" {
        return Ok(Duration::ZERO);
    }
    let split = trimmed
        .find(|c: char| c.is_ascii_alphabetic())
        .ok_or_else(bad)?;
    let (number, unit) = trimmed.split_at(split);
    let value: f64 = number.trim().parse().map_err(|_| bad())?;
    let seconds = match unit {
        "us" | "µs" => value / 1e6,
        "ms" => value / 1e3,
        "s" => value,
        _ => return Err(bad()),
    };
    if !(seconds.is_finite() && seconds >= 0.0) || seconds > 1e6 {
        return Err(bad());
    }
    Ok(Duration::from_secs_f64(seconds))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_what_people_type() {
        assert_eq!(parse_probability("5%").unwrap(), 0.05);
        assert_eq!(parse_probability("0.2").unwrap(), 0.2);
        assert!(parse_probability("five").is_err());
        assert!(parse_probability("NaN").is_err());
        assert_eq!(parse_duration("20ms").unwrap(), Duration::from_millis(20));
        assert_eq!(parse_duration("1.5s").unwrap(), Duration::from_millis(1500));
        assert_eq!(parse_duration("500us").unwrap(), Duration::from_micros(500));
        assert_eq!(parse_duration("0").unwrap(), Duration::ZERO);
        assert!(parse_duration("20").is_err(), "a bare number has no unit");
        assert!(parse_duration("-5ms").is_err());
        assert!(parse_duration("5min").is_err());
    }

    #[test]
    fn every_named_profile_is_valid() {
        for name in ProfileName::ALL {
            name.profile().validate().unwrap();
            assert_eq!(name.as_str().parse::<ProfileName>().unwrap(), name);
        }
        assert!("muddy".parse::<ProfileName>().is_err());
    }

    #[test]
    fn out_of_range_values_name_their_field() {
        let p = AirProfile {
            loss: 1.0,
            ..AirProfile::PERFECT
        };
        assert!(p.validate().unwrap_err().to_string().contains("loss"));
        let p = AirProfile {
            burst_frames: 0.5,
            ..AirProfile::PERFECT
        };
        assert!(matches!(p.validate(), Err(ProfileError::Burst(_))));
        let p = AirProfile {
            jitter: Duration::from_secs(11),
            ..AirProfile::PERFECT
        };
        assert!(p.validate().unwrap_err().to_string().contains("jitter"));
    }
}
