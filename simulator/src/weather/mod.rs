//! Outdoor weather: hourly records from an EnergyPlus weather file or from the built-in synthetic
//! tropical generator, interpolated to any instant of the simulated time.
//!
//! Time is measured in hours since 1 January 00:00 local standard time of a non-leap year; a run
//! longer than a year wraps around to January.

pub mod epw;
pub mod synthetic;

use std::sync::Arc;

use crate::psychro;

/// Hours in the non-leap year every weather source covers.
pub const HOURS_PER_YEAR: usize = 8_760;

/// Where the weather was observed.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Location {
    /// City or station name.
    pub city: String,
    /// ISO country code.
    pub country: String,
    /// Source of the data (for example `IWEC Data` or `synthetic`).
    pub source: String,
    /// WMO station number, when the source has one.
    pub wmo: String,
    /// Latitude, degrees north.
    pub latitude_deg: f64,
    /// Longitude, degrees east.
    pub longitude_deg: f64,
    /// Time zone, hours ahead of UTC.
    pub time_zone_h: f64,
    /// Elevation above sea level, m.
    pub elevation_m: f64,
}

/// The outdoor conditions at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct WeatherSample {
    /// Dry-bulb temperature, °C.
    pub dry_bulb_c: f64,
    /// Dew-point temperature, °C.
    pub dew_point_c: f64,
    /// Relative humidity, %.
    pub rh_pct: f64,
    /// Atmospheric station pressure, Pa.
    pub pressure_pa: f64,
    /// Global horizontal irradiance, W/m².
    pub ghi_w_m2: f64,
    /// Direct normal irradiance, W/m².
    pub dni_w_m2: f64,
    /// Diffuse horizontal irradiance, W/m².
    pub dhi_w_m2: f64,
    /// Wind speed, m/s.
    pub wind_m_s: f64,
}

impl WeatherSample {
    /// Humidity ratio of the outdoor air, kg/kg, from its dew point (vapour pressure = saturation
    /// pressure at the dew point), which is better conditioned than the rounded relative humidity.
    pub fn humidity_ratio(&self) -> f64 {
        psychro::humidity_ratio_from_vapour_pressure(
            psychro::saturation_pressure_pa(self.dew_point_c),
            self.pressure_pa,
        )
    }

    fn lerp(a: &Self, b: &Self, f: f64) -> Self {
        let mix = |x: f64, y: f64| x + (y - x) * f;
        Self {
            dry_bulb_c: mix(a.dry_bulb_c, b.dry_bulb_c),
            dew_point_c: mix(a.dew_point_c, b.dew_point_c),
            rh_pct: mix(a.rh_pct, b.rh_pct),
            pressure_pa: mix(a.pressure_pa, b.pressure_pa),
            ghi_w_m2: mix(a.ghi_w_m2, b.ghi_w_m2),
            dni_w_m2: mix(a.dni_w_m2, b.dni_w_m2),
            dhi_w_m2: mix(a.dhi_w_m2, b.dhi_w_m2),
            wind_m_s: mix(a.wind_m_s, b.wind_m_s),
        }
    }
}

/// A year of hourly weather with its location; cheap to clone (the records are shared).
#[derive(Debug, Clone)]
pub struct Weather {
    location: Arc<Location>,
    /// Row `i` holds the conditions observed at the end of hour `i` (EnergyPlus convention: the
    /// first row is 01:00), with the irradiance summed over that hour.
    hours: Arc<[WeatherSample]>,
}

impl Weather {
    /// Builds a weather year from exactly [`HOURS_PER_YEAR`] hourly rows.
    pub fn from_hours(location: Location, hours: Vec<WeatherSample>) -> Result<Self, WeatherError> {
        if hours.len() != HOURS_PER_YEAR {
            return Err(WeatherError::WrongLength { hours: hours.len() });
        }
        Ok(Self {
            location: Arc::new(location),
            hours: hours.into(),
        })
    }

    /// Reads an EnergyPlus weather file.
    pub fn from_epw_file(path: impl AsRef<std::path::Path>) -> Result<Self, WeatherError> {
        epw::read_file(path.as_ref())
    }

    /// The built-in synthetic tropical year with Singapore's climate statistics, for `seed`.
    pub fn synthetic(seed: u64) -> Self {
        synthetic::singapore_year(seed)
    }

    /// Where the weather was observed.
    pub fn location(&self) -> &Location {
        &self.location
    }

    /// The raw hourly rows.
    pub fn hourly(&self) -> &[WeatherSample] {
        &self.hours
    }

    /// The conditions at `hour` hours after 1 January 00:00, interpolated linearly inside the hour
    /// and wrapped around the year.
    ///
    /// Instantaneous quantities (temperatures, humidity, pressure, wind) are read at the end of
    /// each EPW hour; irradiance, an hourly sum, is placed at the middle of its hour.
    pub fn at_hour(&self, hour: f64) -> WeatherSample {
        let state = self.interpolate(hour, 1.0);
        let solar = self.interpolate(hour, 0.5);
        WeatherSample {
            ghi_w_m2: solar.ghi_w_m2,
            dni_w_m2: solar.dni_w_m2,
            dhi_w_m2: solar.dhi_w_m2,
            ..state
        }
    }

    /// Interpolates the rows placed at times `i + offset_h`.
    fn interpolate(&self, hour: f64, offset_h: f64) -> WeatherSample {
        let n = self.hours.len() as f64;
        let t = (hour - offset_h).rem_euclid(n);
        let i = t.floor() as usize % self.hours.len();
        let j = (i + 1) % self.hours.len();
        WeatherSample::lerp(&self.hours[i], &self.hours[j], t - t.floor())
    }

    /// Monthly means of dry-bulb temperature (°C) and relative humidity (%), January first.
    pub fn monthly_means(&self) -> [(f64, f64); 12] {
        let mut means = [(0.0, 0.0); 12];
        let mut start = 0;
        for (month, days) in DAYS_PER_MONTH.iter().enumerate() {
            let rows = &self.hours[start..start + days * 24];
            let n = rows.len() as f64;
            means[month] = (
                rows.iter().map(|r| r.dry_bulb_c).sum::<f64>() / n,
                rows.iter().map(|r| r.rh_pct).sum::<f64>() / n,
            );
            start += days * 24;
        }
        means
    }
}

/// Days in each month of a non-leap year.
pub const DAYS_PER_MONTH: [usize; 12] = [31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31];

/// Why a weather source could not be read.
#[derive(Debug, thiserror::Error)]
pub enum WeatherError {
    /// The file could not be opened or read.
    #[error("cannot read weather file {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A line of the file is malformed.
    #[error("{path}, line {line}: field {field} ({name}): {reason}")]
    Malformed {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
        /// 1-based field number.
        field: usize,
        /// The field's name in the EPW specification.
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// The file does not hold a whole year of hourly rows.
    #[error("a weather year needs {HOURS_PER_YEAR} hourly rows, found {hours}")]
    WrongLength {
        /// Rows found.
        hours: usize,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp_year() -> Weather {
        let hours = (0..HOURS_PER_YEAR)
            .map(|i| WeatherSample {
                dry_bulb_c: i as f64,
                ..Default::default()
            })
            .collect();
        Weather::from_hours(synthetic::singapore_location(), hours).unwrap()
    }

    #[test]
    fn interpolates_inside_the_hour() {
        let w = ramp_year();
        // Row 0 is 01:00, row 1 is 02:00: at 01:30 we are halfway.
        assert!((w.at_hour(1.5).dry_bulb_c - 0.5).abs() < 1e-12);
        assert!((w.at_hour(2.0).dry_bulb_c - 1.0).abs() < 1e-12);
    }

    #[test]
    fn wraps_around_the_year() {
        let w = ramp_year();
        let a = w.at_hour(10.25);
        let b = w.at_hour(10.25 + 3.0 * HOURS_PER_YEAR as f64);
        assert_eq!(a, b);
        // Midnight of 1 January is the last row of the year (24:00 on 31 December).
        assert!((w.at_hour(0.0).dry_bulb_c - (HOURS_PER_YEAR - 1) as f64).abs() < 1e-9);
    }

    #[test]
    fn rejects_a_short_year() {
        let err = Weather::from_hours(synthetic::singapore_location(), vec![]).unwrap_err();
        assert!(err.to_string().contains("8760"));
    }
}
