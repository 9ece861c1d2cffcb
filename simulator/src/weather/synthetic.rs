//! A synthetic tropical weather year with Singapore's climate statistics, so that the simulator
//! runs with no weather file at all.
//!
//! Each day draws a mean temperature, a mean dew point and a clearness from first-order
//! autoregressive processes around the month's climate normals; hourly values follow the
//! average diurnal profiles. The monthly normals, the day-to-day spread, the lag-one
//! autocorrelation and the diurnal profiles are the statistics of the IWEC typical year for
//! Singapore Changi (WMO 486980, 1.37 °N 103.98 °E, 16 m), the station the paper's weather came from.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::{Location, Weather, WeatherSample, DAYS_PER_MONTH, HOURS_PER_YEAR};
use crate::{psychro, solar};

/// Per month: mean dry bulb (°C), mean dew point (°C), mean daily range of dry bulb (K),
/// standard deviation of daily mean dry bulb (K) and of daily mean dew point (K), mean daily
/// global horizontal irradiation (kWh/m²) and its day-to-day standard deviation.
const NORMALS: [[f64; 7]; 12] = [
    [26.69, 23.47, 5.33, 0.83, 0.64, 4.54, 1.01],
    [27.23, 23.87, 6.03, 0.55, 0.69, 4.99, 0.52],
    [27.61, 24.51, 6.48, 0.66, 0.59, 4.80, 1.38],
    [28.12, 24.70, 6.64, 0.97, 0.34, 4.97, 0.81],
    [28.20, 25.00, 5.25, 0.65, 0.44, 4.67, 0.93],
    [28.46, 24.75, 5.57, 0.96, 0.61, 4.47, 0.74],
    [27.77, 24.42, 5.66, 1.09, 0.57, 4.63, 0.76],
    [27.75, 24.09, 5.69, 0.79, 0.60, 4.51, 0.80],
    [27.22, 23.95, 5.87, 1.00, 0.55, 4.57, 1.25],
    [27.48, 24.49, 5.36, 1.02, 0.43, 4.48, 1.17],
    [26.70, 24.55, 5.33, 0.87, 0.37, 4.23, 0.76],
    [26.34, 23.65, 5.17, 0.90, 0.66, 4.12, 1.07],
];

/// Mean diurnal profile of the dry bulb (K above the daily mean) at hours 01:00..24:00, for a
/// daily range of [`PROFILE_RANGE_K`]; it is scaled to each month's range.
const DRY_BULB_PROFILE_K: [f64; 24] = [
    -1.19, -1.37, -1.50, -1.64, -1.80, -1.82, -1.78, -1.44, -0.24, 0.74, 1.60, 2.14, 2.35, 2.40, 2.26, 1.93,
    1.51, 0.94, 0.26, -0.25, -0.49, -0.70, -0.86, -1.02,
];

/// Daily range the dry-bulb profile above was measured at, K.
const PROFILE_RANGE_K: f64 = 5.7;

/// Mean diurnal profile of the dew point (K above the daily mean) at hours 01:00..24:00.
const DEW_POINT_PROFILE_K: [f64; 24] = [
    0.13, 0.11, 0.11, 0.10, 0.02, 0.03, 0.02, 0.16, 0.25, 0.30, 0.27, 0.16, 0.01, -0.15, -0.22, -0.30, -0.40,
    -0.33, -0.24, -0.15, -0.06, 0.02, 0.08, 0.08,
];

/// Lag-one autocorrelation of daily mean anomalies.
const DAY_TO_DAY_CORRELATION: f64 = 0.42;

/// Standard deviation of the hour-to-hour noise on the dry bulb, K.
const HOURLY_NOISE_K: f64 = 0.35;

/// Mean station pressure, Pa, and mean wind speed, m/s.
const PRESSURE_PA: f64 = 100_790.0;
const WIND_M_S: f64 = 2.2;

/// The location of the synthetic year: Singapore Changi.
pub fn singapore_location() -> Location {
    Location {
        city: "SINGAPORE".into(),
        country: "SGP".into(),
        source: "synthetic".into(),
        wmo: "486980".into(),
        latitude_deg: 1.37,
        longitude_deg: 103.98,
        time_zone_h: 8.0,
        elevation_m: 16.0,
    }
}

/// Generates a synthetic year for `seed`; the same seed always gives the same year.
pub fn singapore_year(seed: u64) -> Weather {
    let location = singapore_location();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut normal = move || -> f64 { StandardNormal.sample(&mut rng) };
    let innovation = (1.0 - DAY_TO_DAY_CORRELATION * DAY_TO_DAY_CORRELATION).sqrt();

    let (mut t_anomaly, mut td_anomaly, mut sky_anomaly) = (0.0, 0.0, 0.0);
    let mut hours = Vec::with_capacity(HOURS_PER_YEAR);
    for (month, days) in DAYS_PER_MONTH.iter().enumerate() {
        let [t_mean, td_mean, range, t_sd, td_sd, ghi_kwh, ghi_sd] = NORMALS[month];
        for _ in 0..*days {
            t_anomaly = DAY_TO_DAY_CORRELATION * t_anomaly + innovation * normal();
            td_anomaly = DAY_TO_DAY_CORRELATION * td_anomaly + innovation * normal();
            sky_anomaly = DAY_TO_DAY_CORRELATION * sky_anomaly + innovation * normal();
            let day_t = t_mean + t_sd * t_anomaly;
            let day_td = td_mean + td_sd * td_anomaly;
            let day_start_h = hours.len() as f64;
            let day_ghi_kwh = (ghi_kwh + ghi_sd * sky_anomaly).clamp(0.8, 7.0);
            let clear_sky_kwh = clear_sky_day_kwh(day_start_h, &location);
            let day_clearness = day_ghi_kwh / clear_sky_kwh;
            for h in 0..24 {
                let dry_bulb_c =
                    day_t + DRY_BULB_PROFILE_K[h] * range / PROFILE_RANGE_K + HOURLY_NOISE_K * normal();
                let dew_point_c = (day_td + DEW_POINT_PROFILE_K[h]).min(dry_bulb_c);
                let rh = psychro::saturation_pressure_pa(dew_point_c)
                    / psychro::saturation_pressure_pa(dry_bulb_c);
                // Irradiance is the sum over the hour ending at h + 1: use the middle of it.
                let (ghi, dni, dhi) =
                    split_irradiance(day_start_h + h as f64 + 0.5, day_clearness, &location);
                hours.push(WeatherSample {
                    dry_bulb_c,
                    dew_point_c,
                    rh_pct: (100.0 * rh).min(100.0),
                    pressure_pa: PRESSURE_PA,
                    ghi_w_m2: ghi,
                    dni_w_m2: dni,
                    dhi_w_m2: dhi,
                    wind_m_s: (WIND_M_S * (1.0 + 0.4 * normal())).max(0.1),
                });
            }
        }
    }
    Weather::from_hours(location, hours).expect("the synthetic year has 8,760 hours")
}

/// Clear-sky global horizontal irradiance after Haurwitz (1945), W/m².
fn clear_sky_ghi_w_m2(cos_zenith: f64) -> f64 {
    if cos_zenith <= 0.01 {
        0.0
    } else {
        1_098.0 * cos_zenith * (-0.057 / cos_zenith).exp()
    }
}

/// Clear-sky irradiation over the day that starts at `day_start_h`, kWh/m².
fn clear_sky_day_kwh(day_start_h: f64, location: &Location) -> f64 {
    (0..24)
        .map(|h| {
            let sun = solar::sun_direction(
                day_start_h + h as f64 + 0.5,
                location.latitude_deg,
                location.longitude_deg,
                location.time_zone_h,
            );
            clear_sky_ghi_w_m2(sun.up)
        })
        .sum::<f64>()
        / 1000.0
}

/// Global, direct-normal and diffuse irradiance for an hour of a day with the given clearness
/// relative to clear sky, splitting global into diffuse and beam by the Erbs correlation.
fn split_irradiance(hour: f64, day_clearness: f64, location: &Location) -> (f64, f64, f64) {
    let sun = solar::sun_direction(
        hour,
        location.latitude_deg,
        location.longitude_deg,
        location.time_zone_h,
    );
    let ghi = clear_sky_ghi_w_m2(sun.up) * day_clearness.min(1.0);
    if ghi <= 0.0 {
        return (0.0, 0.0, 0.0);
    }
    let extraterrestrial_horizontal = solar::extraterrestrial_normal_w_m2(hour) * sun.up;
    let clearness_index = (ghi / extraterrestrial_horizontal).clamp(0.0, 1.0);
    let dhi = ghi * solar::erbs_diffuse_fraction(clearness_index);
    let dni = ((ghi - dhi) / sun.up.max(0.087)).max(0.0);
    (ghi, dni, dhi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_year_other_seed_other_year() {
        let a = singapore_year(7);
        let b = singapore_year(7);
        let c = singapore_year(8);
        assert_eq!(a.hourly(), b.hourly());
        assert_ne!(a.hourly(), c.hourly());
    }

    #[test]
    fn values_are_physical() {
        let w = singapore_year(1);
        for s in w.hourly() {
            assert!((15.0..40.0).contains(&s.dry_bulb_c), "{s:?}");
            assert!(s.dew_point_c <= s.dry_bulb_c);
            assert!((0.0..=100.0).contains(&s.rh_pct));
            assert!(s.ghi_w_m2 >= 0.0 && s.ghi_w_m2 < 1_200.0);
            assert!(s.dni_w_m2 >= 0.0 && s.dhi_w_m2 >= 0.0);
        }
    }

    #[test]
    fn monthly_means_follow_the_normals() {
        let w = singapore_year(3);
        for (month, (t, _)) in w.monthly_means().iter().enumerate() {
            assert!((t - NORMALS[month][0]).abs() < 0.6, "month {month}: {t}");
        }
    }
}
