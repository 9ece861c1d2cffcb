//! What a policy sees and what its actions mean, in one place for training and serving: the
//! observation vector built from a zone's state ([`observation_vector`]) and the command an
//! action vector stands for ([`action_command`]: set-points, or the HVAC off when the problem
//! gives its learners an off switch). The building problem calls both while it trains; the
//! service calls both while it serves; so a served policy gets exactly the inputs it was trained
//! on, and a non-finite action means the same command in either.

use crate::comfort::OutdoorAir;
use crate::sim::SetPoint;

/// Optional observation features beyond (T_in, H_in, T_out, H_out).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Features {
    /// Append the hour of day (0..24).
    pub hour_of_day: bool,
    /// Append the number of occupants present.
    pub occupancy: bool,
    /// Append whether the day is a working day of the occupancy schedule (1, Monday to Friday)
    /// or not (0), from the building's calendar: what an optimal start needs to know.
    #[serde(default)]
    pub workday: bool,
    /// Append the mean radiant temperature, °C: what the occupants' sensation depends on beside
    /// the air, which the zone's walls and mass set and the air temperature does not show
    /// (a globe thermometer in a building; `t_mrt_c` of the bridge's zone state).
    #[serde(default)]
    pub radiant_temperature: bool,
    /// Append the outdoor temperature and humidity of this many following slots.
    pub forecast_slots: usize,
}

/// What a policy sees of one zone at the start of a slot.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PolicyInput {
    /// Indoor air temperature, °C.
    pub t_in_c: f64,
    /// Indoor relative humidity, %.
    pub rh_in_pct: f64,
    /// Outdoor temperature, °C.
    pub t_out_c: f64,
    /// Outdoor relative humidity, %.
    pub rh_out_pct: f64,
    /// Local hour of day, 0..24, for policies that use it.
    pub hour_of_day: Option<f64>,
    /// People present, for policies that use it.
    pub occupants: Option<f64>,
    /// Whether the day is a working day ([`is_workday`]), for policies that use it.
    pub workday: Option<bool>,
    /// Mean radiant temperature, °C, for policies that use it.
    pub t_mrt_c: Option<f64>,
}

impl PolicyInput {
    /// The outdoor air of the state, for the comfort model.
    pub fn outdoor(&self) -> OutdoorAir {
        OutdoorAir {
            t_c: self.t_out_c,
            rh_pct: self.rh_out_pct,
        }
    }
}

/// An observation feature the state lacks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("the observation needs {0}, which the state does not give")]
pub struct MissingFeature(pub &'static str);

/// The names of the optional features a problem observes, as `GET /policies` lists them.
pub fn feature_names(features: &Features) -> Vec<String> {
    let mut names = Vec::new();
    if features.hour_of_day {
        names.push("hour_of_day".to_owned());
    }
    if features.occupancy {
        names.push("occupants".to_owned());
    }
    if features.workday {
        names.push("workday".to_owned());
    }
    if features.radiant_temperature {
        names.push("t_mrt".to_owned());
    }
    if features.forecast_slots > 0 {
        names.push(format!("forecast_{}_slots", features.forecast_slots));
    }
    names
}

/// The observation vector: (T_in, H_in, T_out, H_out), then the hour of day, the occupants, the
/// working day (1 or 0) and the mean radiant temperature when the problem observes them, then the
/// outdoor (temperature, humidity) of each forecast slot.
pub fn observation_vector(
    features: &Features,
    input: &PolicyInput,
    forecast: &[(f64, f64)],
) -> Result<Vec<f32>, MissingFeature> {
    let mut v = Vec::with_capacity(4 + 4 + 2 * features.forecast_slots);
    v.extend([
        input.t_in_c as f32,
        input.rh_in_pct as f32,
        input.t_out_c as f32,
        input.rh_out_pct as f32,
    ]);
    if features.hour_of_day {
        v.push(input.hour_of_day.ok_or(MissingFeature("hour_of_day"))? as f32);
    }
    if features.occupancy {
        v.push(input.occupants.ok_or(MissingFeature("occupants"))? as f32);
    }
    if features.workday {
        v.push(f32::from(u8::from(
            input.workday.ok_or(MissingFeature("workday"))?,
        )));
    }
    if features.radiant_temperature {
        v.push(input.t_mrt_c.ok_or(MissingFeature("t_mrt"))? as f32);
    }
    if forecast.len() < features.forecast_slots {
        return Err(MissingFeature("the outdoor forecast"));
    }
    for &(t, rh) in &forecast[..features.forecast_slots] {
        v.push(t as f32);
        v.push(rh as f32);
    }
    Ok(v)
}

/// Observation scaling constants: the range each component is mapped to [−1, 1] from (values
/// outside stay affine). Fixed, so a policy can be evaluated under another weather file.
const T_IN_RANGE_C: (f32, f32) = (15.0, 35.0);
const RH_RANGE_PCT: (f32, f32) = (30.0, 100.0);
const T_OUT_RANGE_C: (f32, f32) = (20.0, 36.0);

/// The scaling range (low, high) of each component of [`observation_vector`], for a building of
/// `occupants` people at full occupancy.
pub fn observation_bounds(features: &Features, occupants: f32) -> (Vec<f32>, Vec<f32>) {
    let mut low = vec![T_IN_RANGE_C.0, RH_RANGE_PCT.0, T_OUT_RANGE_C.0, RH_RANGE_PCT.0];
    let mut high = vec![T_IN_RANGE_C.1, RH_RANGE_PCT.1, T_OUT_RANGE_C.1, RH_RANGE_PCT.1];
    let mut push = |range: (f32, f32)| {
        low.push(range.0);
        high.push(range.1);
    };
    if features.hour_of_day {
        push((0.0, 24.0));
    }
    if features.occupancy {
        push((0.0, occupants));
    }
    if features.workday {
        push((0.0, 1.0));
    }
    if features.radiant_temperature {
        push(T_IN_RANGE_C);
    }
    for _ in 0..features.forecast_slots {
        push(T_OUT_RANGE_C);
        push(RH_RANGE_PCT);
    }
    (low, high)
}

/// The set-points an action vector (T_set, H_set) stands for, clamped to the bounds. A
/// non-finite temperature takes the lower bound and a non-finite humidity the upper one: the
/// most cooling and the least dehumidification the problem allows.
pub fn action_setpoint(
    t_set_bounds_c: (f64, f64),
    rh_set_bounds_pct: (f64, f64),
    action: &[f32],
) -> SetPoint {
    let (tl, th) = t_set_bounds_c;
    let (hl, hh) = rh_set_bounds_pct;
    let t = f64::from(action[0]);
    let h = f64::from(action[1]);
    SetPoint {
        t_set_c: if t.is_finite() { t.clamp(tl, th) } else { tl },
        rh_set_pct: if h.is_finite() { h.clamp(hl, hh) } else { hh },
    }
}

/// Local hour of day, 0..24, of a Unix time in a building `utc_offset_h` hours ahead of UTC.
pub fn local_hour(unix_s: i64, utc_offset_h: f64) -> f64 {
    (unix_s as f64 / 3600.0 + utc_offset_h).rem_euclid(24.0)
}

/// Local weekday, 0 Monday … 6 Sunday (the simulator's convention), of a Unix time in a building
/// `utc_offset_h` hours ahead of UTC. 1 January 1970 was a Thursday.
pub fn local_weekday(unix_s: i64, utc_offset_h: f64) -> u32 {
    let local_days = ((unix_s as f64 + utc_offset_h * 3600.0) / 86_400.0).floor() as i64;
    (local_days + 3).rem_euclid(7) as u32
}

/// Whether a weekday (0 Monday … 6 Sunday) is a working day: the days the occupancy schedule's
/// weekday profile applies to, Monday to Friday.
pub fn is_workday(weekday: u32) -> bool {
    weekday < 5
}

/// The range of the HVAC switch, the third action component of a problem with an off action:
/// below [`HVAC_OFF_BELOW`] the HVAC is off (no fan, no coil), otherwise it tracks the
/// set-points of the first two components.
pub const HVAC_SWITCH_RANGE: (f32, f32) = (-1.0, 1.0);

/// The switch value below which the HVAC is off.
pub const HVAC_OFF_BELOW: f32 = 0.0;

/// The command an action vector stands for: `None` (the HVAC off) when the problem has an off
/// action and the third component is below [`HVAC_OFF_BELOW`], else the set-points of
/// [`action_setpoint`]. A missing or non-finite switch keeps the HVAC on, the safe side for
/// comfort, so a two-component action (a rule's) always means set-points.
pub fn action_command(
    t_set_bounds_c: (f64, f64),
    rh_set_bounds_pct: (f64, f64),
    hvac_off_action: bool,
    action: &[f32],
) -> Option<SetPoint> {
    let off = hvac_off_action && action.get(2).is_some_and(|&u| u < HVAC_OFF_BELOW);
    (!off).then(|| action_setpoint(t_set_bounds_c, rh_set_bounds_pct, action))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input() -> PolicyInput {
        PolicyInput {
            t_in_c: 25.5,
            rh_in_pct: 61.0,
            t_out_c: 31.0,
            rh_out_pct: 79.0,
            hour_of_day: Some(13.5),
            occupants: Some(12.0),
            workday: Some(true),
            t_mrt_c: Some(27.25),
        }
    }

    #[test]
    fn features_come_in_order_and_missing_ones_are_named() {
        let all = Features {
            hour_of_day: true,
            occupancy: true,
            workday: true,
            radiant_temperature: true,
            forecast_slots: 1,
        };
        let v = observation_vector(&all, &input(), &[(32.0, 70.0)]).unwrap();
        assert_eq!(v, [25.5, 61.0, 31.0, 79.0, 13.5, 12.0, 1.0, 27.25, 32.0, 70.0]);
        let (low, high) = observation_bounds(&all, 30.0);
        assert_eq!((low.len(), high.len()), (v.len(), v.len()));
        assert_eq!((low[5], high[5], low[7], high[7]), (0.0, 30.0, 15.0, 35.0));
        let weekend = PolicyInput {
            workday: Some(false),
            ..input()
        };
        assert_eq!(
            observation_vector(&all, &weekend, &[(32.0, 70.0)]).unwrap()[6],
            0.0
        );
        assert_eq!(
            observation_vector(
                &all,
                &PolicyInput {
                    workday: None,
                    ..input()
                },
                &[(32.0, 70.0)]
            ),
            Err(MissingFeature("workday"))
        );
        let no_hour = PolicyInput {
            hour_of_day: None,
            ..input()
        };
        assert_eq!(
            observation_vector(&all, &no_hour, &[(32.0, 70.0)]),
            Err(MissingFeature("hour_of_day"))
        );
        let no_radiant = PolicyInput {
            t_mrt_c: None,
            ..input()
        };
        assert_eq!(
            observation_vector(&all, &no_radiant, &[(32.0, 70.0)]),
            Err(MissingFeature("t_mrt"))
        );
        assert!(observation_vector(&all, &input(), &[]).is_err());
        assert_eq!(
            feature_names(&all),
            ["hour_of_day", "occupants", "workday", "t_mrt", "forecast_1_slots"]
        );
    }

    /// What a controller observes changes nothing it acts on: the same commands give the same
    /// slots whatever the features, so controllers observing differently are scored alike.
    #[test]
    fn the_features_change_the_observation_only() {
        use crate::env::building::{test_problem, BuildingProblemConfig};
        let plain = BuildingProblemConfig::realistic();
        let mut seeing = plain.clone();
        seeing.features.radiant_temperature = true;
        let (mut a, mut b) = (test_problem(plain), test_problem(seeing));
        let (oa, ob) = (a.reset_to_day(40), b.reset_to_day(40));
        assert_eq!(ob.len(), oa.len() + 1);
        for slot in 0..48 {
            let command = (slot % 5 != 0).then(|| a.setpoint(&[22.0 + (slot % 7) as f32, 55.0]));
            let (sa, sb) = (a.step_command(command), b.step_command(command));
            assert_eq!(a.last_outcome(), b.last_outcome(), "slot {slot}");
            assert_eq!(sa.observation[..4], sb.observation[..4], "slot {slot}");
        }
    }

    #[test]
    fn actions_are_clamped_and_non_finite_ones_take_a_bound() {
        let sp = action_setpoint((18.0, 30.0), (40.0, 80.0), &[35.0, 10.0]);
        assert_eq!((sp.t_set_c, sp.rh_set_pct), (30.0, 40.0));
        let sp = action_setpoint((18.0, 30.0), (40.0, 80.0), &[f32::NAN, f32::INFINITY]);
        assert_eq!((sp.t_set_c, sp.rh_set_pct), (18.0, 80.0));
    }

    #[test]
    fn the_calendar_of_a_unix_time_is_local() {
        // 2023-01-01 00:00 at UTC+8 (2022-12-31 16:00 UTC) was a Sunday, 2026-01-01 a Thursday.
        assert_eq!(local_weekday(1_672_502_400, 8.0), 6);
        assert_eq!(local_hour(1_672_502_400, 8.0), 0.0);
        assert_eq!(local_weekday(1_672_502_400 - 1, 8.0), 5);
        assert_eq!(local_weekday(1_767_196_800, 8.0), 3);
        assert_eq!(local_weekday(0, 0.0), 3);
        assert_eq!(local_weekday(-1, 0.0), 2);
        assert!(is_workday(0) && is_workday(4) && !is_workday(5) && !is_workday(6));
    }

    #[test]
    fn the_switch_turns_the_hvac_off_only_when_the_problem_has_one() {
        let b = ((18.0, 30.0), (40.0, 80.0));
        assert_eq!(action_command(b.0, b.1, true, &[24.0, 60.0, -0.2]), None);
        let on = action_command(b.0, b.1, true, &[24.0, 60.0, 0.0]).unwrap();
        assert_eq!((on.t_set_c, on.rh_set_pct), (24.0, 60.0));
        // Without an off action the switch is ignored; a missing or non-finite one keeps it on.
        assert!(action_command(b.0, b.1, false, &[24.0, 60.0, -1.0]).is_some());
        assert!(action_command(b.0, b.1, true, &[24.0, 60.0]).is_some());
        assert!(action_command(b.0, b.1, true, &[24.0, 60.0, f32::NAN]).is_some());
    }
}
