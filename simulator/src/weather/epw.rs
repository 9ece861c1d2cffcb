//! Reader for EnergyPlus weather files (EPW).
//!
//! The format is described in the EnergyPlus "Auxiliary Programs" manual, section "Weather
//! Converter Program / EnergyPlus Weather File (EPW) Data Dictionary": eight header lines, the
//! first of which is `LOCATION`, then one comma-separated row per hour of the year.

use std::path::Path;

use super::{Location, Weather, WeatherError, WeatherSample, HOURS_PER_YEAR};

/// Number of header lines before the hourly rows.
const HEADER_LINES: usize = 8;

/// One numeric field of an hourly row: its 0-based position, its name in the data dictionary,
/// the EPW "missing" marker, and the physically plausible range.
struct Field {
    index: usize,
    name: &'static str,
    missing: f64,
    range: (f64, f64),
}

impl Field {
    const fn new(index: usize, name: &'static str, missing: f64, range: (f64, f64)) -> Self {
        Self {
            index,
            name,
            missing,
            range,
        }
    }

    /// A temperature field: the data dictionary marks it missing with 99.9 and allows -70..70 °C.
    const fn temperature(index: usize, name: &'static str) -> Self {
        Self::new(index, name, 99.9, (-70.0, 70.0))
    }

    /// A solar radiation field: missing is 9999 and the range 0..1600 W/m², above the solar constant.
    const fn radiation(index: usize, name: &'static str) -> Self {
        Self::new(index, name, 9_999.0, (0.0, 1_600.0))
    }
}

const DRY_BULB: Field = Field::temperature(6, "dry bulb temperature");
const DEW_POINT: Field = Field::temperature(7, "dew point temperature");
const RELATIVE_HUMIDITY: Field = Field::new(8, "relative humidity", 999.0, (0.0, 110.0));
const PRESSURE: Field = Field::new(
    9,
    "atmospheric station pressure",
    999_999.0,
    (31_000.0, 120_000.0),
);
const GHI: Field = Field::radiation(13, "global horizontal radiation");
const DNI: Field = Field::radiation(14, "direct normal radiation");
const DHI: Field = Field::radiation(15, "diffuse horizontal radiation");
const WIND_SPEED: Field = Field::new(21, "wind speed", 999.0, (0.0, 40.0));

/// Reads an EPW file from disk.
pub fn read_file(path: &Path) -> Result<Weather, WeatherError> {
    let text = std::fs::read_to_string(path).map_err(|source| WeatherError::Io {
        path: path.display().to_string(),
        source,
    })?;
    parse(&text, &path.display().to_string())
}

/// Parses the text of an EPW file; `path` only labels the errors.
pub fn parse(text: &str, path: &str) -> Result<Weather, WeatherError> {
    let malformed = |line: usize, field: usize, name: &'static str, reason: String| WeatherError::Malformed {
        path: path.to_owned(),
        line,
        field,
        name,
        reason,
    };
    let mut lines = text.lines().enumerate();
    let (_, first) = lines
        .next()
        .ok_or_else(|| malformed(1, 1, "LOCATION", "the file is empty".into()))?;
    let location =
        parse_location(first).map_err(|(field, name, reason)| malformed(1, field, name, reason))?;

    let mut hours = Vec::with_capacity(HOURS_PER_YEAR);
    for (idx, line) in lines.skip(HEADER_LINES - 1) {
        let line_no = idx + 1;
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').collect();
        let number = |f: &Field| -> Result<f64, WeatherError> {
            let raw = fields.get(f.index).ok_or_else(|| {
                malformed(
                    line_no,
                    f.index + 1,
                    f.name,
                    format!("the row has only {} fields", fields.len()),
                )
            })?;
            let value: f64 = raw
                .trim()
                .parse()
                .map_err(|_| malformed(line_no, f.index + 1, f.name, format!("{raw:?} is not a number")))?;
            if value == f.missing {
                return Err(malformed(
                    line_no,
                    f.index + 1,
                    f.name,
                    format!("missing value ({raw})"),
                ));
            }
            if !(f.range.0..=f.range.1).contains(&value) {
                return Err(malformed(
                    line_no,
                    f.index + 1,
                    f.name,
                    format!("{value} is outside {}..{}", f.range.0, f.range.1),
                ));
            }
            Ok(value)
        };
        hours.push(WeatherSample {
            dry_bulb_c: number(&DRY_BULB)?,
            dew_point_c: number(&DEW_POINT)?,
            rh_pct: number(&RELATIVE_HUMIDITY)?.min(100.0),
            pressure_pa: number(&PRESSURE)?,
            ghi_w_m2: number(&GHI)?,
            dni_w_m2: number(&DNI)?,
            dhi_w_m2: number(&DHI)?,
            wind_m_s: number(&WIND_SPEED)?,
        });
    }
    if hours.len() != HOURS_PER_YEAR {
        return Err(WeatherError::WrongLength { hours: hours.len() });
    }
    Weather::from_hours(location, hours)
}

/// Parses `LOCATION,city,state,country,source,WMO,latitude,longitude,time zone,elevation`.
fn parse_location(line: &str) -> Result<Location, (usize, &'static str, String)> {
    let fields: Vec<&str> = line.split(',').map(str::trim).collect();
    if fields.first() != Some(&"LOCATION") {
        return Err((
            1,
            "LOCATION",
            format!("the first line must start with LOCATION, found {:?}", fields[0]),
        ));
    }
    if fields.len() < 10 {
        return Err((
            fields.len(),
            "LOCATION",
            format!("needs 10 fields, found {}", fields.len()),
        ));
    }
    let number =
        |i: usize, name: &'static str, lo: f64, hi: f64| -> Result<f64, (usize, &'static str, String)> {
            let v: f64 = fields[i]
                .parse()
                .map_err(|_| (i + 1, name, format!("{:?} is not a number", fields[i])))?;
            if !(lo..=hi).contains(&v) {
                return Err((i + 1, name, format!("{v} is outside {lo}..{hi}")));
            }
            Ok(v)
        };
    Ok(Location {
        city: fields[1].to_owned(),
        country: fields[3].to_owned(),
        source: fields[4].to_owned(),
        wmo: fields[5].to_owned(),
        latitude_deg: number(6, "latitude", -90.0, 90.0)?,
        longitude_deg: number(7, "longitude", -180.0, 180.0)?,
        time_zone_h: number(8, "time zone", -12.0, 14.0)?,
        elevation_m: number(9, "elevation", -1000.0, 9999.9)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "LOCATION,SINGAPORE,-,SGP,IWEC Data,486980,1.37,103.98,8.0,16.0\n\
        DESIGN CONDITIONS,0\nTYPICAL/EXTREME PERIODS,0\nGROUND TEMPERATURES,0\n\
        HOLIDAYS/DAYLIGHT SAVINGS,No,0,0,0\nCOMMENTS 1,x\nCOMMENTS 2,x\n\
        DATA PERIODS,1,1,Data,Sunday, 1/ 1,12/31\n";
    const ROW: &str = "1989,1,1,1,60,A,24.7,23.6,94,100900,0,1415,387,0,0,0,0,0,0,0,180,3.2,9,1,16.0,77777,9,999999999,0,0.16,0,88,0,0,0";

    fn year_with(row_1000: &str) -> String {
        let mut text = HEADER.to_owned();
        for i in 0..HOURS_PER_YEAR {
            text.push_str(if i == 1000 { row_1000 } else { ROW });
            text.push('\n');
        }
        text
    }

    #[test]
    fn parses_a_whole_year() {
        let w = parse(&year_with(ROW), "x.epw").unwrap();
        assert_eq!(w.location().wmo, "486980");
        assert_eq!(w.location().time_zone_h, 8.0);
        assert_eq!(w.hourly().len(), HOURS_PER_YEAR);
        assert_eq!(w.hourly()[0].dry_bulb_c, 24.7);
        assert_eq!(w.hourly()[0].pressure_pa, 100_900.0);
        assert_eq!(w.hourly()[0].wind_m_s, 3.2);
    }

    #[test]
    fn names_the_line_and_field_of_a_bad_value() {
        let bad = ROW.replacen("24.7", "hot", 1);
        let err = parse(&year_with(&bad), "x.epw").unwrap_err().to_string();
        // Header lines 1..=8, row 1000 (0-based) is line 1009.
        assert!(err.contains("line 1009"), "{err}");
        assert!(err.contains("field 7"), "{err}");
        assert!(err.contains("dry bulb temperature"), "{err}");
    }

    #[test]
    fn rejects_missing_markers_and_short_rows() {
        let missing = ROW.replacen("100900", "999999", 1);
        let err = parse(&year_with(&missing), "x.epw").unwrap_err().to_string();
        assert!(err.contains("missing value") && err.contains("pressure"), "{err}");
        let short = "1989,1,1,1,60,A,24.7";
        let err = parse(&year_with(short), "x.epw").unwrap_err().to_string();
        assert!(err.contains("only 7 fields"), "{err}");
    }

    #[test]
    fn rejects_a_bad_location_line() {
        let text = year_with(ROW).replacen("1.37", "north", 1);
        let err = parse(&text, "x.epw").unwrap_err().to_string();
        assert!(err.contains("line 1") && err.contains("latitude"), "{err}");
    }
}
