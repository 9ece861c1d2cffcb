//! Just enough of the IDF format to find the controls the engine drives: which zone has a
//! thermostat, which schedule is its humidistat's dehumidifying set-point (and of what class, for
//! the actuator), which ideal loads system serves it, and the number of time steps per hour.
//!
//! An IDF is a list of objects `Class, field, field, …;` with `!` comments to the end of a line;
//! class names and object names are case-insensitive. The engine never edits the file.

use std::path::Path;

/// One object: its class and its fields (the class not included), trimmed.
#[derive(Debug, Clone, PartialEq)]
pub struct IdfObject {
    /// The class, as written.
    pub class: String,
    /// The fields after the class.
    pub fields: Vec<String>,
}

impl IdfObject {
    /// Field `i` (0 is the first after the class), empty when absent.
    pub fn field(&self, i: usize) -> &str {
        self.fields.get(i).map_or("", String::as_str)
    }

    fn is(&self, class: &str) -> bool {
        self.class.eq_ignore_ascii_case(class)
    }
}

/// Splits IDF text into objects.
pub fn parse(text: &str) -> Vec<IdfObject> {
    let without_comments: String = text
        .lines()
        .map(|line| line.split('!').next().unwrap_or_default())
        .collect::<Vec<_>>()
        .join("\n");
    without_comments
        .split(';')
        .filter_map(|object| {
            let mut parts = object.split(',').map(|f| f.trim().to_owned());
            let class = parts.next().filter(|c| !c.is_empty())?;
            Some(IdfObject {
                class,
                fields: parts.collect(),
            })
        })
        .collect()
}

/// What the engine needs to know about the controlled zone, found in the IDF.
#[derive(Debug, Clone, PartialEq)]
pub struct ZoneControls {
    /// The zone with the thermostat.
    pub zone: String,
    /// The humidistat's dehumidifying set-point schedule.
    pub dehumidifying_schedule: String,
    /// That schedule's class (`Schedule:Constant`, `Schedule:Compact`, …): the actuator's
    /// component type.
    pub dehumidifying_schedule_class: String,
    /// The ideal loads air system serving the zone, when there is one.
    pub ideal_loads: Option<String>,
    /// That system's minimum cooling supply air temperature, °C (EnergyPlus's default, 13 °C,
    /// when blank): the supply leaves its coil at this temperature, saturated at most.
    pub cooling_supply_air_c: Option<f64>,
    /// `Timestep`'s number of time steps per hour (EnergyPlus's default, 6, when absent).
    pub time_steps_per_hour: u32,
}

/// Finds the controls of `zone` (or of the only zone with a thermostat when `None`): the one
/// zone of [`EnergyPlusEngine`](super::EnergyPlusEngine). The error says what is missing, naming
/// the object class and the zone.
pub fn zone_controls(objects: &[IdfObject], zone: Option<&str>) -> Result<ZoneControls, String> {
    let zone = match zone {
        Some(zone) => zone.to_owned(),
        None => match thermostat_zones(objects).as_slice() {
            [] => return Err(NO_THERMOSTAT.into()),
            [one] => (*one).to_owned(),
            many => {
                return Err(format!(
                "several zones have a ZoneControl:Thermostat ({}): name the one to control (`--zone NAME`); \
                     this command drives one zone (`setpoint-sim run` drives them all)",
                many.join(", ")
            ))
            }
        },
    };
    controls_of(objects, &zone)
}

/// The controls of every conditioned zone, in the order of their thermostats in the file, or of
/// `zone` alone when given: the zones of [`EnergyPlusBuilding`](super::EnergyPlusBuilding). A
/// conditioned zone is one with a `ZoneControl:Thermostat`; each needs a humidistat with a
/// dehumidifying schedule of its own (the engine sets each zone's humidity through its schedule,
/// so two zones on one schedule could not be told apart). The error names the object at fault.
pub fn zones_to_control(objects: &[IdfObject], zone: Option<&str>) -> Result<Vec<ZoneControls>, String> {
    if let Some(zone) = zone {
        return Ok(vec![controls_of(objects, zone)?]);
    }
    let zones = thermostat_zones(objects);
    if zones.is_empty() {
        return Err(NO_THERMOSTAT.into());
    }
    let mut controls: Vec<ZoneControls> = Vec::with_capacity(zones.len());
    for zone in zones {
        if controls.iter().any(|c| c.zone.eq_ignore_ascii_case(zone)) {
            return Err(format!(
                "zone {zone:?} has two ZoneControl:Thermostat objects: give each zone one thermostat"
            ));
        }
        let next = controls_of(objects, zone)?;
        if let Some(other) = controls.iter().find(|c| {
            c.dehumidifying_schedule
                .eq_ignore_ascii_case(&next.dehumidifying_schedule)
        }) {
            return Err(format!(
                "the ZoneControl:Humidistat objects of zones {:?} and {zone:?} share the dehumidifying \
                 schedule {:?}: the engine sets each zone's humidity set-point through its own schedule, so \
                 give each humidistat a schedule of its own",
                other.zone, next.dehumidifying_schedule
            ));
        }
        controls.push(next);
    }
    Ok(controls)
}

const NO_THERMOSTAT: &str =
    "the input file has no ZoneControl:Thermostat: the engine sets a zone's temperature \
                             set-points through its thermostat's actuators";

/// The zones named by the thermostats, in file order.
fn thermostat_zones(objects: &[IdfObject]) -> Vec<&str> {
    objects
        .iter()
        .filter(|o| o.is("ZoneControl:Thermostat"))
        .map(|t| t.field(1))
        .collect()
}

/// The controls of `zone`, which must have a thermostat and a humidistat.
fn controls_of(objects: &[IdfObject], zone: &str) -> Result<ZoneControls, String> {
    if !thermostat_zones(objects)
        .iter()
        .any(|z| z.eq_ignore_ascii_case(zone))
    {
        return Err(format!(
            "zone {zone:?} has no ZoneControl:Thermostat: the engine sets its temperature set-points \
             through the thermostat's actuators"
        ));
    }
    let humidistat = objects
        .iter()
        .find(|o| o.is("ZoneControl:Humidistat") && o.field(1).eq_ignore_ascii_case(zone))
        .ok_or_else(|| {
            format!(
                "zone {zone:?} has no ZoneControl:Humidistat: the engine sets the humidity set-point \
                 through the humidistat's dehumidifying set-point schedule"
            )
        })?;
    // A blank dehumidifying schedule means the humidifying one serves both.
    let schedule = Some(humidistat.field(3))
        .filter(|s| !s.is_empty())
        .unwrap_or(humidistat.field(2))
        .to_owned();
    let schedule_class = objects
        .iter()
        .find(|o| o.class.to_ascii_lowercase().starts_with("schedule:") && o.field(0).eq_ignore_ascii_case(&schedule))
        .map(|o| o.class.clone())
        .ok_or_else(|| {
            format!(
                "ZoneControl:Humidistat {:?} names the schedule {schedule:?}, which the input file does not define",
                humidistat.field(0)
            )
        })?;
    let time_steps_per_hour = match objects.iter().find(|o| o.is("Timestep")) {
        None => 6,
        Some(t) => t.field(0).parse().map_err(|_| {
            format!(
                "Timestep has {:?} time steps per hour, not a whole number",
                t.field(0)
            )
        })?,
    };
    let ideal_loads = ideal_loads_of(objects, zone);
    let cooling_supply_air_c = match &ideal_loads {
        None => None,
        Some(name) => cooling_supply_air_of(objects, name)?,
    };
    Ok(ZoneControls {
        ideal_loads,
        cooling_supply_air_c,
        zone: zone.to_owned(),
        dehumidifying_schedule: schedule,
        dehumidifying_schedule_class: schedule_class,
        time_steps_per_hour,
    })
}

/// The ideal loads air system in the zone's equipment list, when there is one.
fn ideal_loads_of(objects: &[IdfObject], zone: &str) -> Option<String> {
    let connections = objects
        .iter()
        .find(|o| o.is("ZoneHVAC:EquipmentConnections") && o.field(0).eq_ignore_ascii_case(zone))?;
    let list = objects
        .iter()
        .find(|o| o.is("ZoneHVAC:EquipmentList") && o.field(0).eq_ignore_ascii_case(connections.field(1)))?;
    // Equipment entries of six fields each start after the name and the load distribution scheme.
    (2..list.fields.len())
        .step_by(6)
        .find(|&i| list.field(i).eq_ignore_ascii_case("ZoneHVAC:IdealLoadsAirSystem"))
        .map(|i| list.field(i + 1).to_owned())
}

/// The minimum cooling supply air temperature of the ideal loads system `name` (its sixth field
/// after the name), EnergyPlus's 13 °C when blank; `None` when the file does not define it.
fn cooling_supply_air_of(objects: &[IdfObject], name: &str) -> Result<Option<f64>, String> {
    let Some(system) = objects
        .iter()
        .find(|o| o.is("ZoneHVAC:IdealLoadsAirSystem") && o.field(0).eq_ignore_ascii_case(name))
    else {
        return Ok(None);
    };
    match system.field(6) {
        "" => Ok(Some(13.0)),
        text => text.parse().map(Some).map_err(|_| {
            format!(
                "ZoneHVAC:IdealLoadsAirSystem {name:?} has the minimum cooling supply air temperature {text:?}, not a number"
            )
        }),
    }
}

/// Reads an IDF file and finds the controls of its one zone ([`zone_controls`]).
pub fn zone_controls_of_file(path: &Path, zone: Option<&str>) -> Result<ZoneControls, String> {
    zone_controls(&parse_file(path)?, zone)
}

/// Reads an IDF file and finds the controls of the zones to control ([`zones_to_control`]).
pub fn zones_to_control_of_file(path: &Path, zone: Option<&str>) -> Result<Vec<ZoneControls>, String> {
    zones_to_control(&parse_file(path)?, zone)
}

fn parse_file(path: &Path) -> Result<Vec<IdfObject>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read it: {e}"))?;
    Ok(parse(&text))
}

#[cfg(test)]
mod tests {
    use super::*;

    const PAPER_LAB: &str = include_str!("../../buildings/paper_lab.idf");
    const TWO_ROOMS: &str = include_str!("../../buildings/paper_lab_two_rooms.idf");

    #[test]
    fn finds_the_paper_labs_controls() {
        let controls = zone_controls(&parse(PAPER_LAB), None).unwrap();
        assert_eq!(
            controls,
            ZoneControls {
                zone: "Lab".into(),
                dehumidifying_schedule: "Lab Dehumidifying RH Setpoint".into(),
                dehumidifying_schedule_class: "Schedule:Constant".into(),
                ideal_loads: Some("Lab Ideal Loads".into()),
                cooling_supply_air_c: Some(13.0),
                time_steps_per_hour: 2,
            }
        );
    }

    #[test]
    fn the_ideal_loads_supply_temperature_defaults_as_energyplus_does() {
        let system = |field: &str| {
            parse(&format!(
                "ZoneHVAC:IdealLoadsAirSystem, Loads, , Inlet, , , 50, {field}, 0.0156;"
            ))
        };
        assert_eq!(cooling_supply_air_of(&system("12.5"), "loads"), Ok(Some(12.5)));
        assert_eq!(cooling_supply_air_of(&system(""), "Loads"), Ok(Some(13.0)));
        assert_eq!(cooling_supply_air_of(&system("12.5"), "Other"), Ok(None));
        let error = cooling_supply_air_of(&system("cold"), "Loads").unwrap_err();
        assert!(
            error.contains("\"Loads\"") && error.contains("\"cold\""),
            "{error}"
        );
    }

    #[test]
    fn comments_and_case_do_not_matter() {
        let objects = parse("zonecontrol:thermostat, T, lab ! the zone\n , ctl;\nTIMESTEP,4;");
        assert_eq!(objects.len(), 2);
        assert_eq!(objects[0].fields, ["T", "lab", "ctl"]);
        assert_eq!(objects[1].field(0), "4");
        assert_eq!(objects[1].field(5), "");
    }

    #[test]
    fn missing_controls_are_named() {
        let no_humidistat: String = PAPER_LAB.replace("ZoneControl:Humidistat,", "Output:Variable,");
        let error = zone_controls(&parse(&no_humidistat), None).unwrap_err();
        assert!(
            error.contains("ZoneControl:Humidistat") && error.contains("Lab"),
            "{error}"
        );

        let no_thermostat = PAPER_LAB.replace("ZoneControl:Thermostat,", "Output:Variable,");
        let error = zone_controls(&parse(&no_thermostat), None).unwrap_err();
        assert!(error.contains("ZoneControl:Thermostat"), "{error}");

        let error = zone_controls(&parse(PAPER_LAB), Some("Office")).unwrap_err();
        assert!(
            error.contains("\"Office\"") && error.contains("ZoneControl:Thermostat"),
            "{error}"
        );
    }

    #[test]
    fn a_blank_dehumidifying_schedule_falls_back_to_the_humidifying_one() {
        let text = "ZoneControl:Thermostat,T,Z,C;ZoneControl:Humidistat,H,Z,RH;Schedule:Compact,RH,Any;";
        let controls = zone_controls(&parse(text), None).unwrap();
        assert_eq!(controls.dehumidifying_schedule, "RH");
        assert_eq!(controls.dehumidifying_schedule_class, "Schedule:Compact");
        assert_eq!(controls.ideal_loads, None);
        assert_eq!(controls.time_steps_per_hour, 6);
    }

    #[test]
    fn every_thermostat_makes_a_zone_to_control_in_file_order() {
        let objects = parse(TWO_ROOMS);
        let zones = zones_to_control(&objects, None).unwrap();
        let summary: Vec<(&str, &str, Option<&str>)> = zones
            .iter()
            .map(|c| {
                (
                    c.zone.as_str(),
                    c.dehumidifying_schedule.as_str(),
                    c.ideal_loads.as_deref(),
                )
            })
            .collect();
        assert_eq!(
            summary,
            [
                (
                    "West Lab",
                    "West Lab Dehumidifying RH Setpoint",
                    Some("West Lab Ideal Loads")
                ),
                (
                    "East Lab",
                    "East Lab Dehumidifying RH Setpoint",
                    Some("East Lab Ideal Loads")
                ),
            ]
        );
        assert!(zones
            .iter()
            .all(|c| c.time_steps_per_hour == 2 && c.dehumidifying_schedule_class == "Schedule:Constant"));
        // `--zone NAME` restricts to that zone, whatever the case.
        let east = zones_to_control(&objects, Some("east lab")).unwrap();
        assert_eq!(east.len(), 1);
        assert_eq!(east[0].ideal_loads.as_deref(), Some("East Lab Ideal Loads"));
        // The one-zone engine names the zones to choose from.
        let error = zone_controls(&objects, None).unwrap_err();
        assert!(
            error.contains("West Lab, East Lab") && error.contains("--zone NAME"),
            "{error}"
        );
        // A one-zone file is one zone either way.
        assert_eq!(
            zones_to_control(&parse(PAPER_LAB), None).unwrap(),
            [zone_controls(&parse(PAPER_LAB), None).unwrap()]
        );
    }

    #[test]
    fn a_conditioned_zone_without_its_own_humidistat_schedule_is_named() {
        let no_humidistat = TWO_ROOMS.replace(
            "ZoneControl:Humidistat,\n    East Lab Humidistat,",
            "Output:Variable,\n    East Lab Humidistat,",
        );
        assert_ne!(no_humidistat, TWO_ROOMS);
        let error = zones_to_control(&parse(&no_humidistat), None).unwrap_err();
        assert!(
            error.contains("\"East Lab\"") && error.contains("ZoneControl:Humidistat"),
            "{error}"
        );
        // The west room alone is still fine.
        assert!(zones_to_control(&parse(&no_humidistat), Some("West Lab")).is_ok());

        // Two humidistats on one schedule: the engine could not set them apart.
        let shared = TWO_ROOMS.replace(
            "East Lab Dehumidifying RH Setpoint; !-",
            "West Lab Dehumidifying RH Setpoint; !-",
        );
        assert_ne!(shared, TWO_ROOMS);
        let error = zones_to_control(&parse(&shared), None).unwrap_err();
        assert!(
            error.contains("\"West Lab\"")
                && error.contains("\"East Lab\"")
                && error.contains("West Lab Dehumidifying RH Setpoint"),
            "{error}"
        );

        let error = zones_to_control(&parse("Timestep,2;"), None).unwrap_err();
        assert!(error.contains("ZoneControl:Thermostat"), "{error}");
    }
}
