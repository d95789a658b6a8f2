//! Tractive-power energy model: a stand-in for the paper's VESIM model of
//! its compact plug-in hybrid (figures in the scenario's `[energy]`).
//!
//! Tractive force `F = m a f_rot + ½ rho Cd A v² + Cr m g` (flat road).
//! Battery power is `F v / eta_drive` when the wheels take power and
//! `max(F v eta_regen, -P_regen_max)` when they give it back (the rest goes
//! to the friction brakes), plus the auxiliary load.

use crate::scenario::EnergySpec;

/// Standard gravity, m/s².
const G_MPS2: f64 = 9.80665;

/// Joules in one kilowatt-hour.
pub const J_PER_KWH: f64 = 3.6e6;

/// kWh in one US gallon of gasoline (EPA MPGe convention).
pub const KWH_PER_GALLON: f64 = 33.705;

/// Metres in one statute mile.
pub const M_PER_MILE: f64 = 1609.344;

/// The model of one vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnergyModel {
    spec: EnergySpec,
}

impl EnergyModel {
    /// A model from the scenario's figures.
    pub fn new(spec: EnergySpec) -> Self {
        EnergyModel { spec }
    }

    /// Tractive force at the wheels, newtons.
    pub fn tractive_force_n(&self, v_mps: f64, a_mps2: f64) -> f64 {
        let s = &self.spec;
        let inertia = s.mass_kg * a_mps2 * s.rotating_mass_factor;
        let drag =
            0.5 * s.air_density_kg_m3 * s.drag_coefficient * s.frontal_area_m2 * v_mps * v_mps;
        // Rolling resistance only acts on a moving wheel.
        let rolling = if v_mps > 0.0 {
            s.rolling_resistance * s.mass_kg * G_MPS2
        } else {
            0.0
        };
        inertia + drag + rolling
    }

    /// Battery power, watts (negative while regenerating).
    pub fn battery_power_w(&self, v_mps: f64, a_mps2: f64) -> f64 {
        let s = &self.spec;
        let wheel_w = self.tractive_force_n(v_mps, a_mps2) * v_mps;
        let traction_w = if wheel_w >= 0.0 {
            wheel_w / s.drive_efficiency
        } else {
            (wheel_w * s.regen_efficiency).max(-s.regen_power_limit_kw * 1000.0)
        };
        traction_w + s.auxiliary_power_kw * 1000.0
    }

    /// Battery energy over one step of `dt_s` from speed `v0_mps` with
    /// constant acceleration `a_mps2`, joules: the power at the step's
    /// midpoint speed (exact for the kinetic term, second order for drag).
    pub fn step_energy_j(&self, v0_mps: f64, a_mps2: f64, dt_s: f64) -> f64 {
        let v_end = (v0_mps + a_mps2 * dt_s).max(0.0);
        self.battery_power_w(0.5 * (v0_mps + v_end), a_mps2) * dt_s
    }

    /// Kinetic energy at `v_mps` including rotating parts, joules.
    pub fn kinetic_energy_j(&self, v_mps: f64) -> f64 {
        0.5 * self.spec.mass_kg * self.spec.rotating_mass_factor * v_mps * v_mps
    }

    /// Battery energy of a zone with the change of kinetic energy valued at
    /// the battery, so a zone is neither charged for speed the vehicle
    /// carries out of it nor credited for speed it brought in.
    ///
    /// A gain of kinetic energy is subtracted at its cost (`/ eta_drive`), a
    /// loss is added back at what regeneration could at best have recovered
    /// (`* eta_regen`); with these the result is never negative (the zone's
    /// losses plus auxiliary load), which a per-zone MPGe needs — a raw
    /// battery figure turns negative in a zone where vehicles only slow down.
    pub fn kinetic_neutral_energy_j(
        &self,
        battery_j: f64,
        v_entry_mps: f64,
        v_exit_mps: f64,
    ) -> f64 {
        let d_ke = self.kinetic_energy_j(v_exit_mps) - self.kinetic_energy_j(v_entry_mps);
        if d_ke >= 0.0 {
            battery_j - d_ke / self.spec.drive_efficiency
        } else {
            battery_j - d_ke * self.spec.regen_efficiency
        }
    }
}

/// Miles per gallon of gasoline equivalent for `distance_m` on `energy_j`;
/// infinite when no energy was used.
pub fn mpge(distance_m: f64, energy_j: f64) -> f64 {
    let kwh = energy_j / J_PER_KWH;
    if kwh <= 0.0 {
        return f64::INFINITY;
    }
    (distance_m / M_PER_MILE) / (kwh / KWH_PER_GALLON)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> EnergySpec {
        EnergySpec {
            mass_kg: 1575.0,
            rotating_mass_factor: 1.05,
            drag_coefficient: 0.30,
            frontal_area_m2: 2.2,
            rolling_resistance: 0.010,
            air_density_kg_m3: 1.2,
            drive_efficiency: 0.90,
            regen_efficiency: 0.60,
            regen_power_limit_kw: 30.0,
            auxiliary_power_kw: 0.5,
        }
    }

    #[test]
    fn constant_speed_cruise_matches_a_hand_computation() {
        let m = EnergyModel::new(spec());
        // 1 km at 15 m/s: drag 0.5*1.2*0.3*2.2*225 = 89.1 N, rolling
        // 0.01*1575*9.80665 = 154.455 N; 243.555 N * 1000 m / 0.9
        // = 270.617 kJ at the battery, plus 0.5 kW for 66.667 s = 33.333 kJ.
        let dt: f64 = 0.1;
        let steps = (1000.0 / 15.0 / dt).round() as usize;
        let e: f64 = (0..steps).map(|_| m.step_energy_j(15.0, 0.0, dt)).sum();
        let t = steps as f64 * dt;
        let d = 15.0 * t;
        let expected = (89.1 + 154.454_737_5) * d / 0.9 + 500.0 * t;
        assert!((e - expected).abs() < 1e-6 * expected, "{e} vs {expected}");
        let kwh = e / J_PER_KWH;
        assert!((kwh - 0.08443).abs() < 5e-4, "{kwh}");
        // A steady cruise without charging losses: about 250 MPGe.
        let mpge = mpge(d, e);
        assert!(mpge > 150.0 && mpge < 400.0, "{mpge}");
    }

    #[test]
    fn hard_braking_regeneration_is_capped() {
        let m = EnergyModel::new(spec());
        // 3 m/s^2 at 20 m/s: wheel power -93 kW, times 0.6 is -56 kW: capped at 30 kW.
        let p = m.battery_power_w(20.0, -3.0);
        assert!((p - (-30_000.0 + 500.0)).abs() < 1e-9, "{p}");
        // Gentle braking below the cap recovers eta_regen of the wheel power.
        let f = m.tractive_force_n(10.0, -0.3);
        let expected = f * 10.0 * 0.6 + 500.0;
        assert!(f < 0.0);
        assert!((m.battery_power_w(10.0, -0.3) - expected).abs() < 1e-9);
        assert!(expected > -30_000.0);
    }

    #[test]
    fn standstill_draws_only_the_auxiliary_load() {
        let m = EnergyModel::new(spec());
        assert_eq!(m.battery_power_w(0.0, 0.0), 500.0);
    }

    #[test]
    fn kinetic_neutral_energy_of_a_braking_zone_is_not_negative() {
        let m = EnergyModel::new(spec());
        // Brake from 18 m/s to 8 m/s at 1 m/s^2: the raw battery energy is
        // negative (regeneration), the kinetic-neutral one is the losses.
        let dt = 0.01;
        let mut v = 18.0;
        let mut e = 0.0;
        while v > 8.0 {
            e += m.step_energy_j(v, -1.0, dt);
            v -= dt;
        }
        assert!(e < 0.0, "{e}");
        let neutral = m.kinetic_neutral_energy_j(e, 18.0, v);
        assert!(neutral > 0.0, "{neutral}");
        // Cruising keeps its raw energy.
        assert_eq!(m.kinetic_neutral_energy_j(1234.0, 10.0, 10.0), 1234.0);
    }
}
