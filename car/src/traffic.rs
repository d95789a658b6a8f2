//! The virtual vehicles the head unit has heard of, from their BSMs' VR tags,
//! and the choice of the putative leader (paper, "VD Controller
//! Integration"): among the vehicles of the car's control zone, the nearest
//! one ahead by distance to the merging zone.

use j2735::{resolve_sec_mark, Bsm};
use std::collections::HashMap;

/// What the head unit keeps of one virtual vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VirtualVehicle {
    /// Its BSM TemporaryID.
    pub temporary_id: [u8; 4],
    /// Its control zone z.
    pub control_zone: u16,
    /// Its distance to the merging-zone entry.
    pub distance_to_mz_m: f64,
    /// Its merge time, rebuilt from secMark + time to merge (Unix seconds).
    pub merge_time_s: f64,
    /// Its speed, m/s (its best-known stand-in for the speed at its merge).
    pub speed_mps: Option<f64>,
    /// When its last BSM arrived (receiver clock, Unix ms).
    pub heard_ms: i64,
}

/// Why a BSM did not enter the table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ignored {
    /// The car's own BSM, echoed back.
    Own,
    /// No secMark, so no absolute merge time.
    NoSecMark,
    /// The sender is in no control zone (it leaves the table).
    NoControlZone,
    /// The tag lacks the time to merge or the distance.
    IncompleteTag,
    /// Not a virtual vehicle (its TemporaryID is outside the reserved
    /// range): its elevation and size are its own, not a VR tag.
    NotVirtual,
}

/// Most virtual vehicles kept at once (a simulator's corridor holds far fewer).
pub const MAX_VEHICLES: usize = 1024;

/// Inserts `value` under `id` into a table of at most [`MAX_VEHICLES`]
/// senders: a flood of new ids evicts the longest-silent one (`heard_ms`).
pub(crate) fn insert_bounded<V>(
    table: &mut HashMap<[u8; 4], V>,
    id: [u8; 4],
    value: V,
    heard_ms: impl Fn(&V) -> i64,
) {
    if table.len() >= MAX_VEHICLES && !table.contains_key(&id) {
        let stalest = table
            .iter()
            .min_by_key(|(_, v)| heard_ms(v))
            .map(|(k, _)| *k);
        if let Some(k) = stalest {
            table.remove(&k);
        }
    }
    table.insert(id, value);
}

/// The virtual vehicles heard recently.
#[derive(Debug, Clone, Default)]
pub struct Traffic {
    vehicles: HashMap<[u8; 4], VirtualVehicle>,
}

impl Traffic {
    /// Takes in one virtual vehicle's BSM received at `now_ms`.
    pub fn on_bsm(&mut self, bsm: &Bsm, own_id: [u8; 4], now_ms: i64) -> Result<(), Ignored> {
        if bsm.temporary_id == own_id {
            return Err(Ignored::Own);
        }
        if !j2735::is_virtual_id(bsm.temporary_id) {
            return Err(Ignored::NotVirtual);
        }
        let tag = bsm.vr_tag();
        let Some(zone) = tag.control_zone else {
            self.vehicles.remove(&bsm.temporary_id);
            return Err(Ignored::NoControlZone);
        };
        let sent_ms = bsm
            .sec_mark_ms
            .and_then(|m| resolve_sec_mark(m, now_ms))
            .ok_or(Ignored::NoSecMark)?;
        let (Some(ttm_s), Some(distance_m)) = (tag.time_to_merge_s, tag.distance_to_mz_m) else {
            return Err(Ignored::IncompleteTag);
        };
        insert_bounded(
            &mut self.vehicles,
            bsm.temporary_id,
            VirtualVehicle {
                temporary_id: bsm.temporary_id,
                control_zone: zone,
                distance_to_mz_m: distance_m,
                merge_time_s: sent_ms as f64 / 1000.0 + ttm_s,
                speed_mps: bsm.speed_mps,
                heard_ms: now_ms,
            },
            |v| v.heard_ms,
        );
        Ok(())
    }

    /// Forgets vehicles not heard from for longer than `timeout_ms`.
    pub fn expire(&mut self, now_ms: i64, timeout_ms: i64) {
        self.vehicles
            .retain(|_, v| now_ms - v.heard_ms <= timeout_ms);
    }

    /// How many vehicles are known.
    pub fn len(&self) -> usize {
        self.vehicles.len()
    }

    /// True when no vehicle is known.
    pub fn is_empty(&self) -> bool {
        self.vehicles.is_empty()
    }

    /// The putative leader in zone `zone` for a car `own_distance_to_mz_m`
    /// from the merging zone: the candidate of that zone with the largest
    /// distance still smaller than the car's (ties: the later merge time,
    /// the tighter constraint).
    pub fn leader(&self, zone: u16, own_distance_to_mz_m: f64) -> Option<&VirtualVehicle> {
        self.vehicles
            .values()
            .filter(|v| v.control_zone == zone && v.distance_to_mz_m < own_distance_to_mz_m)
            .max_by(|a, b| {
                a.distance_to_mz_m
                    .total_cmp(&b.distance_to_mz_m)
                    .then(a.merge_time_s.total_cmp(&b.merge_time_s))
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use j2735::VrTag;

    fn bsm(id: u8, zone: Option<u16>, distance_m: f64, ttm_s: f64, sec_mark_ms: u16) -> Bsm {
        let mut b = Bsm {
            temporary_id: [0x56, 0, 0, id],
            sec_mark_ms: Some(sec_mark_ms),
            speed_mps: Some(10.0),
            ..Bsm::default()
        };
        b.set_vr_tag(&VrTag {
            time_to_merge_s: Some(ttm_s),
            distance_to_mz_m: Some(distance_m),
            control_zone: zone,
        });
        b
    }

    #[test]
    fn leader_is_the_nearest_ahead_in_the_same_zone() {
        let now_ms = 1_702_566_000_000; // secMark 0 of a minute
        let mut t = Traffic::default();
        t.on_bsm(&bsm(1, Some(1), 20.0, 2.0, 0), [9; 4], now_ms)
            .unwrap();
        t.on_bsm(&bsm(2, Some(1), 50.0, 5.0, 0), [9; 4], now_ms)
            .unwrap();
        t.on_bsm(&bsm(3, Some(1), 90.0, 9.0, 0), [9; 4], now_ms)
            .unwrap();
        t.on_bsm(&bsm(4, Some(2), 60.0, 6.0, 0), [9; 4], now_ms)
            .unwrap();
        let l = t.leader(1, 70.0).unwrap();
        assert_eq!(l.temporary_id, [0x56, 0, 0, 2]);
        assert!((l.merge_time_s - (1_702_566_000.0 + 5.0)).abs() < 1e-6);
        assert!(t.leader(1, 10.0).is_none());
        assert!(t.leader(3, 100.0).is_none());
    }

    #[test]
    fn merge_time_uses_the_minute_nearest_the_receiver() {
        // Sent at second 59.9 of the previous minute, received 0.2 s later.
        let now_ms = 1_702_566_000_100;
        let mut t = Traffic::default();
        t.on_bsm(&bsm(1, Some(1), 20.0, 3.0, 59_900), [9; 4], now_ms)
            .unwrap();
        let l = t.leader(1, 30.0).unwrap();
        assert!((l.merge_time_s - (1_702_565_999.9 + 3.0)).abs() < 1e-6);
    }

    #[test]
    fn a_real_vehicles_elevation_and_width_are_no_tag() {
        // A third-party car: elevation 2.5 m and width 201 cm would read as
        // time to merge 0.25 s and control zone 201.
        let mut real = bsm(1, Some(201), 20.0, 0.25, 0);
        real.temporary_id = [0x12, 0x34, 0x56, 0x78];
        let mut t = Traffic::default();
        assert_eq!(
            t.on_bsm(&real, [9; 4], 1_702_566_000_000),
            Err(Ignored::NotVirtual)
        );
        assert_eq!(t.len(), 0);
        assert!(t.leader(201, 100.0).is_none());
    }

    #[test]
    fn the_table_is_bounded() {
        let mut t = Traffic::default();
        for k in 0..(MAX_VEHICLES as u32 + 10) {
            let mut b = bsm(0, Some(1), 20.0, 2.0, 0);
            b.temporary_id = (0x5600_0000 | k).to_be_bytes();
            t.on_bsm(&b, [0xFF; 4], 1_702_566_000_000 + i64::from(k))
                .unwrap();
        }
        assert_eq!(t.len(), MAX_VEHICLES);
    }

    #[test]
    fn own_echo_untagged_and_stale_vehicles_are_dropped() {
        let now_ms = 1_702_566_000_000;
        let mut t = Traffic::default();
        assert_eq!(
            t.on_bsm(&bsm(9, Some(1), 20.0, 2.0, 0), [0x56, 0, 0, 9], now_ms),
            Err(Ignored::Own)
        );
        t.on_bsm(&bsm(1, Some(1), 20.0, 2.0, 0), [9; 4], now_ms)
            .unwrap();
        assert_eq!(
            t.on_bsm(&bsm(1, None, 20.0, 2.0, 0), [9; 4], now_ms),
            Err(Ignored::NoControlZone)
        );
        assert!(t.is_empty());
        t.on_bsm(&bsm(1, Some(1), 20.0, 2.0, 0), [9; 4], now_ms)
            .unwrap();
        t.expire(now_ms + 1001, 1000);
        assert!(t.is_empty());
    }
}
