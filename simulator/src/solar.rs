//! Solar geometry and the irradiance falling on building surfaces.
//!
//! Sun position after Spencer (1971) as given in Duffie & Beckman, "Solar Engineering of Thermal
//! Processes" (4th ed.), eqs. 1.4.2 (equation of time), 1.5.3 (solar time), 1.6.1b (declination);
//! incidence on a tilted surface from the sun's direction vector (equivalent to eq. 1.6.2), and the
//! isotropic-sky model of Liu & Jordan (eq. 2.15.1) for the diffuse and ground-reflected parts.

use std::f64::consts::PI;

/// Solar constant, W/m² (Duffie & Beckman §1.2).
pub const SOLAR_CONSTANT_W_M2: f64 = 1_367.0;

/// The sun's direction as a unit vector in local (east, north, up) coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SunDirection {
    /// Eastward component.
    pub east: f64,
    /// Northward component.
    pub north: f64,
    /// Upward component: the cosine of the zenith angle.
    pub up: f64,
}

/// Sun direction at `hour` hours after 1 January 00:00 local standard time.
pub fn sun_direction(hour: f64, latitude_deg: f64, longitude_deg: f64, time_zone_h: f64) -> SunDirection {
    let day_of_year = (hour / 24.0).floor().rem_euclid(365.0) + 1.0;
    let b = 2.0 * PI * (day_of_year - 1.0) / 365.0;
    // Equation of time in minutes (eq. 1.4.2) and declination in radians (eq. 1.6.1b).
    let equation_of_time_min = 229.2
        * (0.000_075 + 0.001_868 * b.cos()
            - 0.032_077 * b.sin()
            - 0.014_615 * (2.0 * b).cos()
            - 0.040_89 * (2.0 * b).sin());
    let declination = 0.006_918 - 0.399_912 * b.cos() + 0.070_257 * b.sin() - 0.006_758 * (2.0 * b).cos()
        + 0.000_907 * (2.0 * b).sin()
        - 0.002_697 * (3.0 * b).cos()
        + 0.001_48 * (3.0 * b).sin();
    // Solar time (eq. 1.5.3, with longitudes east-positive) and hour angle, morning negative.
    let clock_h = hour.rem_euclid(24.0);
    let solar_time_h = clock_h + (4.0 * (longitude_deg - 15.0 * time_zone_h) + equation_of_time_min) / 60.0;
    let hour_angle = (15.0 * (solar_time_h - 12.0)).to_radians();
    let phi = latitude_deg.to_radians();
    SunDirection {
        east: -declination.cos() * hour_angle.sin(),
        north: declination.sin() * phi.cos() - declination.cos() * phi.sin() * hour_angle.cos(),
        up: phi.sin() * declination.sin() + phi.cos() * declination.cos() * hour_angle.cos(),
    }
}

/// Extraterrestrial irradiance on a plane normal to the sun, W/m² (eq. 1.4.1b, simplified form).
pub fn extraterrestrial_normal_w_m2(hour: f64) -> f64 {
    let day_of_year = (hour / 24.0).floor().rem_euclid(365.0) + 1.0;
    SOLAR_CONSTANT_W_M2 * (1.0 + 0.033 * (2.0 * PI * day_of_year / 365.0).cos())
}

/// Total irradiance on a surface of `tilt_deg` (0 horizontal, 90 vertical) facing `azimuth_deg`
/// (clockwise from north), W/m², by the isotropic-sky model (eq. 2.15.1).
pub fn surface_irradiance_w_m2(
    sun: SunDirection,
    dni_w_m2: f64,
    dhi_w_m2: f64,
    ghi_w_m2: f64,
    tilt_deg: f64,
    azimuth_deg: f64,
    ground_reflectance: f64,
) -> f64 {
    let tilt = tilt_deg.to_radians();
    let azimuth = azimuth_deg.to_radians();
    let normal = (tilt.sin() * azimuth.sin(), tilt.sin() * azimuth.cos(), tilt.cos());
    let cos_incidence = sun.east * normal.0 + sun.north * normal.1 + sun.up * normal.2;
    let beam = if sun.up > 0.0 {
        dni_w_m2 * cos_incidence.max(0.0)
    } else {
        0.0
    };
    let sky_view = (1.0 + tilt.cos()) / 2.0;
    let ground_view = (1.0 - tilt.cos()) / 2.0;
    beam + dhi_w_m2 * sky_view + ghi_w_m2 * ground_reflectance * ground_view
}

/// Diffuse fraction of global horizontal irradiance from the hourly clearness index, after Erbs,
/// Klein & Duffie (1982) (Duffie & Beckman eq. 2.10.1).
pub fn erbs_diffuse_fraction(clearness_index: f64) -> f64 {
    let k = clearness_index;
    if k <= 0.22 {
        1.0 - 0.09 * k
    } else if k <= 0.80 {
        0.9511 - 0.1604 * k + 4.388 * k * k - 16.638 * k.powi(3) + 12.336 * k.powi(4)
    } else {
        0.165
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sun_is_high_at_solar_noon_near_the_equator() {
        // Singapore: solar noon is about 13:00 local time (UTC+8, longitude 104 °E).
        let sun = sun_direction(80.0 * 24.0 + 13.1, 1.37, 103.98, 8.0);
        assert!(sun.up > 0.98, "{sun:?}");
        let midnight = sun_direction(80.0 * 24.0 + 1.0, 1.37, 103.98, 8.0);
        assert!(midnight.up < -0.9);
    }

    #[test]
    fn east_wall_sees_the_morning_sun() {
        let morning = sun_direction(100.0 * 24.0 + 9.0, 1.37, 103.98, 8.0);
        let east = surface_irradiance_w_m2(morning, 600.0, 100.0, 500.0, 90.0, 90.0, 0.2);
        let west = surface_irradiance_w_m2(morning, 600.0, 100.0, 500.0, 90.0, 270.0, 0.2);
        assert!(east > west + 200.0, "east {east}, west {west}");
        // A shaded vertical wall gets half the sky and half the ground.
        assert!((west - (50.0 + 50.0)).abs() < 1e-9);
    }

    #[test]
    fn horizontal_surface_sees_the_global_irradiance() {
        let sun = sun_direction(172.0 * 24.0 + 13.0, 1.37, 103.98, 8.0);
        let ghi = 100.0 + 600.0 * sun.up;
        let horizontal = surface_irradiance_w_m2(sun, 600.0, 100.0, ghi, 0.0, 0.0, 0.2);
        assert!((horizontal - ghi).abs() < 1e-9);
    }
}
