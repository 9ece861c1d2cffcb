//! The building description: a TOML file with every parameter and its unit, checked on load.
//!
//! [`BuildingConfig::paper_lab`] is the laboratory of the paper; other buildings are other files
//! with the same fields (see `simulator/buildings/paper_lab.toml` for the documented template).

use std::path::Path;

use serde::{Deserialize, Serialize};

/// The paper's laboratory, embedded so that the simulator needs no file.
pub const PAPER_LAB_TOML: &str = include_str!("../buildings/paper_lab.toml");

/// A whole building (one thermal zone).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BuildingConfig {
    /// Short identifier.
    pub name: String,
    /// One line for people.
    pub description: String,
    /// Floor area and height.
    pub geometry: Geometry,
    /// Opaque exterior walls.
    #[serde(default)]
    pub walls: Vec<Wall>,
    /// Glazing.
    #[serde(default)]
    pub windows: Vec<Window>,
    /// The roof, when it is exposed.
    pub roof: Option<Roof>,
    /// Surface constants of the envelope.
    pub envelope: Envelope,
    /// Internal thermal mass.
    pub thermal_mass: ThermalMass,
    /// Outdoor air leaking in.
    pub infiltration: Infiltration,
    /// People.
    pub occupancy: Occupancy,
    /// Computers and monitors.
    pub equipment: Equipment,
    /// Lights.
    pub lighting: Lighting,
    /// Heating, ventilation and air conditioning.
    pub hvac: Hvac,
}

/// Floor area and ceiling height.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Geometry {
    /// Conditioned floor area, m².
    pub floor_area_m2: f64,
    /// Floor-to-ceiling height, m.
    pub ceiling_height_m: f64,
}

/// An opaque exterior wall.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wall {
    /// Label.
    pub name: String,
    /// Direction the wall faces, degrees clockwise from north.
    pub azimuth_deg: f64,
    /// Net opaque area, m².
    pub area_m2: f64,
    /// Thermal transmittance, W/(m²·K).
    pub u_w_m2k: f64,
    /// Solar absorptance of the outer surface, 0..1.
    pub solar_absorptance: f64,
}

/// A window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Window {
    /// Label.
    pub name: String,
    /// Direction the window faces, degrees clockwise from north.
    pub azimuth_deg: f64,
    /// Glazed area, m².
    pub area_m2: f64,
    /// Thermal transmittance, W/(m²·K).
    pub u_w_m2k: f64,
    /// Solar heat gain coefficient of the glazing, 0..1.
    pub shgc: f64,
    /// Fraction of the incident irradiance left by external shading and the frame, 0..1.
    pub shading_factor: f64,
}

/// An exposed, horizontal roof.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Roof {
    /// Area, m².
    pub area_m2: f64,
    /// Thermal transmittance, W/(m²·K).
    pub u_w_m2k: f64,
    /// Solar absorptance of the outer surface, 0..1.
    pub solar_absorptance: f64,
}

/// Surface constants of the envelope.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Envelope {
    /// External surface resistance, m²·K/W (ISO 6946: 0.04).
    pub external_surface_resistance_m2k_w: f64,
    /// Albedo of the ground in front of the facades, 0..1.
    pub ground_reflectance: f64,
    /// Mean difference Δθ_er between the outdoor air and the apparent sky temperature, K, for the
    /// envelope's long-wave loss to the sky (ISO 13790 §11.3.5, eq. 46):
    /// Φ_r = F_r·R_se·U·A·h_r·Δθ_er, with h_r = 5ε W/(m²·K) (ε = 0.9) and the form factor F_r 1
    /// for the roof and 0.5 for walls and windows. ISO 13790 §11.4.6 gives 11 K in intermediate
    /// zones, 13 K in the tropics and 9 K in sub-polar zones. 0, the default and `paper_lab.toml`'s
    /// (which the reported figures were made with), leaves the term out.
    #[serde(default)]
    pub sky_temperature_difference_k: f64,
}

/// Internal thermal mass (ISO 13790 §12.3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThermalMass {
    /// Internal heat capacity per floor area, J/(m²·K).
    pub heat_capacity_j_m2k: f64,
    /// Effective mass area as a multiple of the floor area.
    pub effective_mass_area_factor: f64,
    /// Heat capacity of the air node as a multiple of the room air's.
    pub air_capacity_multiplier: f64,
    /// Moisture capacity of the air node as a multiple of the room air's.
    pub moisture_capacity_multiplier: f64,
    /// Share of the radiant gains (the solar gains and half the internal ones) that the mass node
    /// takes. Absent: ISO 13790 eq. C.2's A_m/A_t, which ties it to the effective mass area.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radiant_mass_share: Option<f64>,
    /// Heat-transfer coefficient between the air and the surfaces, W/(m²·K) of the area facing
    /// the zone (h_is, so H_is = h_is·A_t). Absent: ISO 13790 eq. C.3's 3.45. Lower values let
    /// the surfaces, and so the mean radiant temperature, sit further from the air.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub surface_coefficient_w_m2k: Option<f64>,
}

impl ThermalMass {
    /// ISO 13790 eq. C.3's air–surface coefficient, W/(m²·K).
    pub const ISO_SURFACE_COEFFICIENT_W_M2K: f64 = 3.45;

    /// The air–surface coefficient in use, W/(m²·K).
    pub fn surface_coefficient(&self) -> f64 {
        self.surface_coefficient_w_m2k
            .unwrap_or(Self::ISO_SURFACE_COEFFICIENT_W_M2K)
    }
}

/// Outdoor air leaking in at the outdoor temperature and humidity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Infiltration {
    /// Air changes per hour, 1/h.
    pub air_changes_per_h: f64,
}

/// People and their schedule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Occupancy {
    /// Number of occupants at full occupancy.
    pub occupants: u32,
    /// Sensible heat per person, W.
    pub sensible_w_per_person: f64,
    /// Latent heat per person, W.
    pub latent_w_per_person: f64,
    /// Weekday of 1 January, 0 Monday … 6 Sunday.
    pub first_weekday: u32,
    /// Fraction present in each hour of a weekday.
    pub weekday_profile: Vec<f64>,
    /// Fraction present in each hour of a weekend day.
    pub weekend_profile: Vec<f64>,
    /// Draw the number present from a binomial around the profile.
    pub stochastic: bool,
}

/// Computers with monitors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Equipment {
    /// Number of computers.
    pub computers: u32,
    /// Power of a computer with its monitor in use, W.
    pub active_w_per_computer: f64,
    /// Power of an idle or sleeping computer with its monitor, W.
    pub idle_w_per_computer: f64,
}

/// Lights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lighting {
    /// Installed lighting power density, W/m².
    pub w_m2: f64,
    /// Fraction on when nobody is present, 0..1.
    pub unoccupied_fraction: f64,
}

/// The air-conditioning system: a chilled-water cooling coil with a VAV fan and, where the
/// building has one, a heater, under a dual set-point thermostat: the controller's temperature
/// set-point is the cooling set-point, the heating set-point sits below it
/// ([`Hvac::heating_setpoint`]) and between the two the coil and heater are idle (the dead band).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hvac {
    /// Total (sensible + latent) cooling capacity of the coil, kW thermal.
    pub cooling_capacity_kw: f64,
    /// Heating capacity, kW thermal; 0 for a building without heating.
    pub heating_capacity_kw: f64,
    /// Heating efficiency (electric to thermal).
    pub heating_efficiency: f64,
    /// Where the heating set-point sits (a dead band below the cooling set-point by default).
    #[serde(default)]
    pub heating_setpoint: HeatingSetpoint,
    /// Plant COP at the rated outdoor temperature.
    pub cop_rated: f64,
    /// Outdoor temperature of the rating, °C.
    pub cop_rated_outdoor_c: f64,
    /// Fall of the COP per kelvin of outdoor temperature above the rating, 1/K.
    pub cop_slope_per_k: f64,
    /// Lowest COP of the plant.
    pub cop_min: f64,
    /// Highest COP of the plant.
    pub cop_max: f64,
    /// Chilled-water supply temperature, °C (the Carnot bound's cold side).
    pub chilled_water_supply_c: f64,
    /// Condensing temperature above the outdoor temperature, K (the Carnot bound's hot side).
    pub condenser_approach_k: f64,
    /// The coil cannot dry the air below saturation at this temperature, °C.
    pub coil_apparatus_dew_point_c: f64,
    /// Supply air temperature of a wet coil, °C: while the coil cools, the air it delivers leaves
    /// it saturated at this temperature, so cooling dries the room even when the humidistat asks
    /// for nothing (an EnergyPlus ideal-loads system's minimum cooling supply air temperature).
    /// Absent: the coil removes only the moisture the humidity set-point asks for.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coil_supply_air_c: Option<f64>,
    /// Whether the system can add moisture.
    pub humidifier: bool,
    /// Fan power per supply flow at design flow, kW/(m³/s).
    pub fan_specific_power_kw_per_m3_s: f64,
    /// Supply-to-room temperature difference at design, K.
    pub supply_delta_t_k: f64,
    /// Minimum flow of the variable-air-volume fan as a fraction of design flow.
    pub fan_min_flow_fraction: f64,
    /// HVAC control sub-steps per 30-minute slot.
    pub substeps_per_slot: u32,
}

/// The heating set-point of the dual set-point thermostat. In TOML, `heating_setpoint =
/// { dead_band_k = 3.0 }` or `heating_setpoint = { fixed_c = 20.0 }`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum HeatingSetpoint {
    /// This many kelvin below the cooling set-point. 0 gives a single set-point that both heats
    /// and cools.
    DeadBandK(f64),
    /// A fixed temperature from the building file, °C; never above the cooling set-point.
    FixedC(f64),
}

impl Default for HeatingSetpoint {
    /// 3 K below the cooling set-point: ASHRAE 90.1-2019 §6.4.3.1.2 asks zone thermostats that
    /// heat and cool for a dead band of at least 5 °F (2.8 K).
    fn default() -> Self {
        Self::DeadBandK(3.0)
    }
}

impl Hvac {
    /// The heating set-point that goes with a cooling set-point, °C; `None` for a building
    /// without heating (no heating capacity).
    pub fn heating_setpoint_c(&self, cooling_setpoint_c: f64) -> Option<f64> {
        if self.heating_capacity_kw <= 0.0 {
            return None;
        }
        Some(match self.heating_setpoint {
            HeatingSetpoint::DeadBandK(k) => cooling_setpoint_c - k,
            HeatingSetpoint::FixedC(c) => c.min(cooling_setpoint_c),
        })
    }
}

/// Why a building description was rejected.
#[derive(Debug, thiserror::Error)]
pub enum BuildingError {
    /// The file could not be read.
    #[error("cannot read building file {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The TOML does not match the schema.
    #[error("building file {path}: {source}")]
    Parse {
        /// The file.
        path: String,
        /// What the parser said, with the line.
        source: toml::de::Error,
    },
    /// A value is outside its physical range.
    #[error("building {building}: {field} = {value} is invalid: {expected}")]
    Invalid {
        /// The building's name.
        building: String,
        /// Dotted path of the field.
        field: String,
        /// The value found.
        value: String,
        /// What it must be.
        expected: &'static str,
    },
}

impl BuildingConfig {
    /// Share of the radiant gains that ISO 13790 eq. C.3 lets out through the windows,
    /// H_w/(9.1·A_t) with A_t = 4.5 times the floor area.
    pub fn window_radiant_share(&self) -> f64 {
        let h_w: f64 = self.windows.iter().map(|w| w.u_w_m2k * w.area_m2).sum();
        h_w / (9.1 * 4.5 * self.geometry.floor_area_m2)
    }

    /// The paper's laboratory.
    pub fn paper_lab() -> Self {
        Self::from_toml_str(PAPER_LAB_TOML, "paper_lab.toml").expect("the embedded building is valid")
    }

    /// Reads and checks a building file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, BuildingError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| BuildingError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Parses and checks a building description; `path` only labels the errors.
    pub fn from_toml_str(text: &str, path: &str) -> Result<Self, BuildingError> {
        let config: Self = toml::from_str(text).map_err(|source| BuildingError::Parse {
            path: path.to_owned(),
            source,
        })?;
        config.validate()?;
        Ok(config)
    }

    /// Checks every value against its physical range.
    pub fn validate(&self) -> Result<(), BuildingError> {
        let invalid = |field: String, value: f64, expected: &'static str| BuildingError::Invalid {
            building: self.name.clone(),
            field,
            value: value.to_string(),
            expected,
        };
        let positive = |field: &str, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(invalid(field.to_owned(), value, "a finite number above 0"))
            }
        };
        let non_negative = |field: &str, value: f64| {
            if value.is_finite() && value >= 0.0 {
                Ok(())
            } else {
                Err(invalid(field.to_owned(), value, "a finite number of at least 0"))
            }
        };
        let fraction = |field: &str, value: f64| {
            if (0.0..=1.0).contains(&value) {
                Ok(())
            } else {
                Err(invalid(field.to_owned(), value, "a fraction between 0 and 1"))
            }
        };
        positive("geometry.floor_area_m2", self.geometry.floor_area_m2)?;
        positive("geometry.ceiling_height_m", self.geometry.ceiling_height_m)?;
        for (i, w) in self.walls.iter().enumerate() {
            non_negative(&format!("walls[{i}].area_m2"), w.area_m2)?;
            positive(&format!("walls[{i}].u_w_m2k"), w.u_w_m2k)?;
            fraction(&format!("walls[{i}].solar_absorptance"), w.solar_absorptance)?;
        }
        for (i, w) in self.windows.iter().enumerate() {
            non_negative(&format!("windows[{i}].area_m2"), w.area_m2)?;
            positive(&format!("windows[{i}].u_w_m2k"), w.u_w_m2k)?;
            fraction(&format!("windows[{i}].shgc"), w.shgc)?;
            fraction(&format!("windows[{i}].shading_factor"), w.shading_factor)?;
        }
        if let Some(roof) = &self.roof {
            non_negative("roof.area_m2", roof.area_m2)?;
            positive("roof.u_w_m2k", roof.u_w_m2k)?;
            fraction("roof.solar_absorptance", roof.solar_absorptance)?;
        }
        non_negative(
            "envelope.external_surface_resistance_m2k_w",
            self.envelope.external_surface_resistance_m2k_w,
        )?;
        fraction("envelope.ground_reflectance", self.envelope.ground_reflectance)?;
        non_negative(
            "envelope.sky_temperature_difference_k",
            self.envelope.sky_temperature_difference_k,
        )?;
        positive(
            "thermal_mass.heat_capacity_j_m2k",
            self.thermal_mass.heat_capacity_j_m2k,
        )?;
        if let Some(share) = self.thermal_mass.radiant_mass_share {
            let most = 1.0 - self.window_radiant_share();
            if !(0.0..=most).contains(&share) {
                return Err(invalid(
                    "thermal_mass.radiant_mass_share".into(),
                    share,
                    "a share from 0 to 1 less what the windows take back (ISO 13790 eq. C.3)",
                ));
            }
        }
        if let Some(h) = self.thermal_mass.surface_coefficient_w_m2k {
            positive("thermal_mass.surface_coefficient_w_m2k", h)?;
        }
        positive(
            "thermal_mass.effective_mass_area_factor",
            self.thermal_mass.effective_mass_area_factor,
        )?;
        if self.thermal_mass.air_capacity_multiplier < 1.0 {
            return Err(invalid(
                "thermal_mass.air_capacity_multiplier".into(),
                self.thermal_mass.air_capacity_multiplier,
                "at least 1 (the air itself)",
            ));
        }
        if self.thermal_mass.moisture_capacity_multiplier < 1.0 {
            return Err(invalid(
                "thermal_mass.moisture_capacity_multiplier".into(),
                self.thermal_mass.moisture_capacity_multiplier,
                "at least 1 (the air itself)",
            ));
        }
        positive(
            "infiltration.air_changes_per_h",
            self.infiltration.air_changes_per_h,
        )?;
        let occ = &self.occupancy;
        non_negative("occupancy.sensible_w_per_person", occ.sensible_w_per_person)?;
        non_negative("occupancy.latent_w_per_person", occ.latent_w_per_person)?;
        if occ.first_weekday > 6 {
            return Err(invalid(
                "occupancy.first_weekday".into(),
                occ.first_weekday as f64,
                "0 (Monday) to 6 (Sunday)",
            ));
        }
        for (name, profile) in [
            ("weekday_profile", &occ.weekday_profile),
            ("weekend_profile", &occ.weekend_profile),
        ] {
            if profile.len() != 24 {
                return Err(invalid(
                    format!("occupancy.{name}"),
                    profile.len() as f64,
                    "24 hourly fractions",
                ));
            }
            for (h, &f) in profile.iter().enumerate() {
                fraction(&format!("occupancy.{name}[{h}]"), f)?;
            }
        }
        non_negative(
            "equipment.active_w_per_computer",
            self.equipment.active_w_per_computer,
        )?;
        non_negative(
            "equipment.idle_w_per_computer",
            self.equipment.idle_w_per_computer,
        )?;
        non_negative("lighting.w_m2", self.lighting.w_m2)?;
        fraction("lighting.unoccupied_fraction", self.lighting.unoccupied_fraction)?;
        let h = &self.hvac;
        non_negative("hvac.cooling_capacity_kw", h.cooling_capacity_kw)?;
        non_negative("hvac.heating_capacity_kw", h.heating_capacity_kw)?;
        positive("hvac.heating_efficiency", h.heating_efficiency)?;
        match h.heating_setpoint {
            HeatingSetpoint::DeadBandK(k) => non_negative("hvac.heating_setpoint.dead_band_k", k)?,
            HeatingSetpoint::FixedC(c) if !(-20.0..=40.0).contains(&c) => {
                return Err(invalid(
                    "hvac.heating_setpoint.fixed_c".into(),
                    c,
                    "a temperature between -20 and 40 °C",
                ));
            }
            HeatingSetpoint::FixedC(_) => {}
        }
        positive("hvac.cop_min", h.cop_min)?;
        if h.cop_max.is_nan() || h.cop_max < h.cop_min {
            return Err(invalid("hvac.cop_max".into(), h.cop_max, "at least hvac.cop_min"));
        }
        positive("hvac.cop_rated", h.cop_rated)?;
        non_negative("hvac.cop_slope_per_k", h.cop_slope_per_k)?;
        positive("hvac.condenser_approach_k", h.condenser_approach_k)?;
        positive(
            "hvac.fan_specific_power_kw_per_m3_s",
            h.fan_specific_power_kw_per_m3_s,
        )?;
        positive("hvac.supply_delta_t_k", h.supply_delta_t_k)?;
        if let Some(t) = h.coil_supply_air_c {
            if !(t >= h.coil_apparatus_dew_point_c && t <= 20.0) {
                return Err(invalid(
                    "hvac.coil_supply_air_c".into(),
                    t,
                    "a temperature from hvac.coil_apparatus_dew_point_c to 20 °C",
                ));
            }
        }
        fraction("hvac.fan_min_flow_fraction", h.fan_min_flow_fraction)?;
        if !(1..=60).contains(&h.substeps_per_slot) {
            return Err(invalid(
                "hvac.substeps_per_slot".into(),
                h.substeps_per_slot as f64,
                "1 to 60",
            ));
        }
        Ok(())
    }

    /// Room air volume, m³.
    pub fn volume_m3(&self) -> f64 {
        self.geometry.floor_area_m2 * self.geometry.ceiling_height_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_lab_has_the_papers_numbers() {
        let lab = BuildingConfig::paper_lab();
        assert_eq!(lab.geometry.floor_area_m2, 307.0);
        assert_eq!(lab.occupancy.occupants, 30);
        assert_eq!(lab.equipment.computers, 40);
        assert_eq!(lab.infiltration.air_changes_per_h, 0.67);
    }

    #[test]
    fn a_bad_value_names_its_field() {
        let text = PAPER_LAB_TOML.replace("air_changes_per_h = 0.67", "air_changes_per_h = -1.0");
        let err = BuildingConfig::from_toml_str(&text, "x.toml")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("infiltration.air_changes_per_h") && err.contains("-1"),
            "{err}"
        );
    }

    #[test]
    fn a_radiant_mass_share_beyond_what_the_windows_leave_is_refused() {
        let lab = BuildingConfig::paper_lab();
        assert_eq!(lab.thermal_mass.radiant_mass_share, None);
        let mut heavy = lab.clone();
        heavy.thermal_mass.radiant_mass_share = Some(0.8);
        heavy.validate().unwrap();
        heavy.thermal_mass.radiant_mass_share = Some(1.0 - lab.window_radiant_share() + 1e-6);
        let err = heavy.validate().unwrap_err().to_string();
        assert!(err.contains("thermal_mass.radiant_mass_share"), "{err}");
        heavy.thermal_mass.radiant_mass_share = Some(-0.1);
        assert!(heavy.validate().is_err());
    }

    #[test]
    fn the_air_surface_coefficient_is_iso_s_unless_set_and_must_be_positive() {
        let mut lab = BuildingConfig::paper_lab();
        assert_eq!(lab.thermal_mass.surface_coefficient(), 3.45);
        lab.thermal_mass.surface_coefficient_w_m2k = Some(1.6);
        lab.validate().unwrap();
        assert_eq!(lab.thermal_mass.surface_coefficient(), 1.6);
        lab.thermal_mass.surface_coefficient_w_m2k = Some(0.0);
        let err = lab.validate().unwrap_err().to_string();
        assert!(err.contains("thermal_mass.surface_coefficient_w_m2k"), "{err}");
    }

    #[test]
    fn an_unknown_field_is_reported_with_its_line() {
        let text = PAPER_LAB_TOML.replace("[infiltration]", "[infiltration]\nair_change = 2");
        let err = BuildingConfig::from_toml_str(&text, "x.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("air_change") && err.contains("line"), "{err}");
    }
}
