//! `setpoint demo`: the whole system on the embedded SQLite database. It trains (or loads) a DDPG
//! policy, starts `setpoint serve` and `setpoint-sim run` as two processes that exchange rows
//! through the database for a simulated week, prints KPIs against the fixed rule, draws plots, and
//! leaves the API up.

use crate::env::building::HumidityLimit;
use crate::sim::psychro::humidity_ratio;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use plotters::style::RGBColor;

use super::serve::generate_token;
use super::train::TrainArgs;
use crate::comfort::ComfortModel;
use crate::plot::{line_chart, Series};
use crate::sim::bridge::{self, ZoneStateRow};
use crate::sim::{BuildingConfig, Environment, SetPoint, Weather};

/// Options of `setpoint demo`.
#[derive(Debug, Clone, clap::Args)]
pub struct DemoArgs {
    /// Output directory: database, policy, plots.
    #[arg(long, default_value = "demo-out")]
    pub out: PathBuf,
    /// Use this trained policy instead of training one.
    #[arg(long)]
    pub policy: Option<PathBuf>,
    /// Simulated hours of DDPG training when no policy exists yet.
    #[arg(long, default_value_t = 6_000.0)]
    pub train_hours: f64,
    /// Simulated days exchanged through the database.
    #[arg(long, default_value_t = 7)]
    pub days: u64,
    /// Zones simulated in lockstep.
    #[arg(long, default_value_t = 2)]
    pub zones: usize,
    /// Address of the API.
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub listen: String,
    /// Exit after the run instead of leaving the API up.
    #[arg(long)]
    pub no_serve: bool,
    /// Seed of the synthetic weather, the occupancy and the training.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// KPIs of a controller over the demo week, summed over zones.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Kpis {
    /// HVAC electricity, kWh.
    pub hvac_kwh: f64,
    /// HVAC electricity per floor area, kWh/m².
    pub hvac_kwh_per_m2: f64,
    /// Mean comfort value M.
    pub mean_comfort: f64,
    /// Mean |M|.
    pub mean_abs_comfort: f64,
    /// Share of occupied slots with |M| > 0.5.
    pub occupied_violation_share: f64,
    /// Mean indoor temperature, °C.
    pub mean_t_in: f64,
    /// Mean indoor RH, %.
    pub mean_rh_in: f64,
    /// Highest indoor RH, %.
    pub max_rh_in: f64,
    /// Share of occupied slots beyond the humidity limit (0.012 kg/kg or 65 % RH, see
    /// [`HumidityLimit`]).
    pub occupied_humidity_violation_share: f64,
}

struct KillOnDrop(Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

impl DemoArgs {
    /// Runs the demo.
    pub fn run(self) -> anyhow::Result<()> {
        anyhow::ensure!(
            self.days >= 1 && self.zones >= 1,
            "--days and --zones must be at least 1"
        );
        std::fs::create_dir_all(&self.out)
            .with_context(|| format!("while creating {}", self.out.display()))?;
        let out = self.out.canonicalize()?;
        let comfort: Arc<dyn ComfortModel> = Arc::new(crate::comfort::embedded_model()?);

        // 1. The policy.
        let policy_dir = match &self.policy {
            Some(dir) => dir.clone(),
            None => {
                let dir = out.join("policy-ddpg");
                if crate::train::PolicyDir::new(&dir).trained_kind().is_some() {
                    println!("demo: using the DDPG policy trained earlier in {}", dir.display());
                } else {
                    println!(
                        "demo: training DDPG on {} simulated hours (the comfort network as Φ)…",
                        self.train_hours
                    );
                    let started = Instant::now();
                    TrainArgs::demo_ddpg(self.train_hours, self.seed, dir.clone())
                        .run_with(Arc::clone(&comfort))?;
                    println!("demo: trained in {:.0} s", started.elapsed().as_secs_f64());
                }
                dir
            }
        };
        let comfort_file = out.join("comfort_bayes_net.json");
        std::fs::write(&comfort_file, crate::comfort::EMBEDDED_MODEL_JSON)?;

        // 2. A fresh database, the service and the simulator as two processes.
        let db_path = out.join("demo.db");
        for suffix in ["", "-wal", "-shm"] {
            let _ = std::fs::remove_file(format!("{}{suffix}", db_path.display()));
        }
        let url = format!("sqlite://{}", db_path.display());
        let token = generate_token();
        let exe = std::env::current_exe().context("while locating the setpoint binary")?;
        let sim_exe = exe.with_file_name(format!("setpoint-sim{}", std::env::consts::EXE_SUFFIX));
        if !sim_exe.is_file() {
            bail!(
                "{} not found: build both binaries (scripts/setup.sh)",
                sim_exe.display()
            );
        }
        let serve = Command::new(&exe)
            .args(["serve", "--database-url", &url, "--listen", &self.listen])
            .arg("--policy")
            .arg(&policy_dir)
            .arg("--comfort-model")
            .arg(&comfort_file)
            .env("SETPOINT_API_TOKEN", token.expose())
            .env(
                "SETPOINT_POLICY_DIRS",
                format!("[{:?}]", out.display().to_string()),
            )
            .env("SETPOINT_JOBS_DIR", out.join("jobs"))
            .stdout(Stdio::inherit())
            .stderr(Stdio::inherit())
            .spawn()
            .context("while starting setpoint serve")?;
        let mut serve = KillOnDrop(serve);
        let base = format!("http://{}", self.listen);
        wait_healthy(&base, &mut serve.0)?;
        println!("demo: controller service up at {base}; the dashboard is at {base}/ (it updates live)");

        let hours = self.days * 24;
        let started = Instant::now();
        let sim = Command::new(&sim_exe)
            .args([
                "run",
                "--database-url",
                &url,
                "--zones",
                &self.zones.to_string(),
                "--hours",
                &hours.to_string(),
            ])
            .args(["--seed", &self.seed.to_string(), "--json"])
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .output()
            .context("while running setpoint-sim")?;
        if !sim.status.success() {
            bail!("setpoint-sim run failed ({})", sim.status);
        }
        println!(
            "demo: {} zones × {} slots exchanged through {} in {:.1} s",
            self.zones,
            hours * 2,
            db_path.display(),
            started.elapsed().as_secs_f64()
        );

        // 3. KPIs against the fixed rule, and plots.
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()?;
        let db = runtime.block_on(bridge::Database::connect(&url))?;
        let building = BuildingConfig::paper_lab();
        let area = building.geometry.floor_area_m2 * self.zones as f64;
        let mut ddpg_rows = Vec::new();
        let mut setpoints = Vec::new();
        for i in 1..=self.zones {
            let (mut states, mut sps) =
                runtime.block_on(bridge::zone_history(&db, &format!("zone-{i:03}"), 100_000))?;
            states.reverse();
            sps.reverse();
            ddpg_rows.push(states);
            setpoints.push(sps);
        }
        runtime.block_on(db.close());
        let template = Environment::new(&building, Weather::synthetic(self.seed), self.seed)?;
        let ddpg = kpis_from_rows(&ddpg_rows, comfort.as_ref(), area, template.pressure_pa());
        let (fixed, fixed_series) = fixed_rule_kpis(
            &template,
            self.zones,
            self.seed,
            hours * 2,
            comfort.as_ref(),
            area,
        );

        println!();
        let title = format!("KPI ({} days, {} zones)", self.days, self.zones);
        println!("{title:<28}{:>14}{:>14}", "DDPG", "fixed 24/60");
        let row = |name: &str, a: f64, b: f64| println!("{name:<28}{a:>14.3}{b:>14.3}");
        row("HVAC electricity, kWh", ddpg.hvac_kwh, fixed.hvac_kwh);
        row("HVAC kWh/m²", ddpg.hvac_kwh_per_m2, fixed.hvac_kwh_per_m2);
        row("mean comfort M", ddpg.mean_comfort, fixed.mean_comfort);
        row("mean |M|", ddpg.mean_abs_comfort, fixed.mean_abs_comfort);
        row(
            "occupied |M|>0.5 share",
            ddpg.occupied_violation_share,
            fixed.occupied_violation_share,
        );
        row("mean indoor T, °C", ddpg.mean_t_in, fixed.mean_t_in);
        row("mean indoor RH, %", ddpg.mean_rh_in, fixed.mean_rh_in);
        row("max indoor RH, %", ddpg.max_rh_in, fixed.max_rh_in);
        row(
            "occupied humidity-limit share",
            ddpg.occupied_humidity_violation_share,
            fixed.occupied_humidity_violation_share,
        );
        if fixed.hvac_kwh > 0.0 {
            let saving = 100.0 * (1.0 - ddpg.hvac_kwh / fixed.hvac_kwh);
            let (amount, direction) = if saving >= 0.0 {
                (saving, "less")
            } else {
                (-saving, "more")
            };
            // A saving counts only at the rule's comfort: say what the comfort was.
            println!(
                "DDPG uses {amount:.1} % {direction} HVAC electricity than the fixed rule, with {:.1} % of \
                 occupied slots beyond |M| > 0.5 (the rule: {:.1} %){}",
                100.0 * ddpg.occupied_violation_share,
                100.0 * fixed.occupied_violation_share,
                if ddpg.occupied_violation_share > fixed.occupied_violation_share + 0.01 {
                    "; not a saving at equal comfort (`setpoint experiment baselines` compares \
                     controllers at it)"
                } else {
                    ""
                }
            );
        }
        std::fs::write(
            out.join("kpis.json"),
            serde_json::to_string_pretty(&serde_json::json!({"ddpg": ddpg, "fixed": fixed}))?,
        )?;
        let plots = write_plots(
            &out,
            &ddpg_rows[0],
            &setpoints[0],
            &fixed_series,
            comfort.as_ref(),
        )?;
        for p in plots {
            println!("plot: {}", p.display());
        }

        if self.no_serve {
            drop(serve);
            return Ok(());
        }
        println!();
        println!(
            "The API is up at {base} (ctrl-c to stop). Bearer token for changes: {}",
            token.expose()
        );
        println!("Dashboard: {base}/ (fleet, zone charts, policies, training, comfort explorer; enter the token there to switch policies)");
        println!("  curl -s -X POST {base}/setpoint -H 'content-type: application/json' \\");
        println!("       -d '{{\"t_in\":26,\"rh_in\":65,\"t_out\":31,\"rh_out\":80}}'");
        let status = serve.0.wait()?;
        println!("demo: service exited ({status})");
        Ok(())
    }
}

fn wait_healthy(base: &str, child: &mut Child) -> anyhow::Result<()> {
    let client = reqwest::blocking::Client::builder()
        .timeout(Duration::from_secs(2))
        .build()?;
    let deadline = Instant::now() + Duration::from_secs(60);
    while Instant::now() < deadline {
        if let Some(status) = child.try_wait()? {
            bail!("setpoint serve exited early ({status}); is {base} already in use? (--listen)");
        }
        if client
            .get(format!("{base}/health"))
            .send()
            .is_ok_and(|r| r.status().is_success())
        {
            return Ok(());
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    bail!("setpoint serve did not become healthy at {base} within 60 s")
}

fn sensation(comfort: &dyn ComfortModel, t: f64, rh: f64, tr: f64, t_out: f64, rh_out: f64) -> f64 {
    comfort.sensation(&crate::comfort::ComfortInputs {
        ta_c: t,
        tr_c: tr,
        rh_pct: rh,
        vel_m_s: 0.1,
        met: 1.1,
        clo: 0.5,
        t_out_c: Some(t_out),
        rh_out_pct: Some(rh_out),
    })
}

/// Sums one controller's slots into [`Kpis`].
struct KpiSum {
    kpis: Kpis,
    slots: f64,
    occupied: f64,
    violations: f64,
    humidity_violations: f64,
    pressure_pa: f64,
}

impl KpiSum {
    fn new(pressure_pa: f64) -> Self {
        Self {
            kpis: Kpis::default(),
            slots: 0.0,
            occupied: 0.0,
            violations: 0.0,
            humidity_violations: 0.0,
            pressure_pa,
        }
    }

    /// One slot: the room at its end, whether someone was present, its HVAC electricity.
    fn add(&mut self, comfort: &dyn ComfortModel, room: &Room, occupied: bool, hvac_kwh: f64) {
        let m = sensation(
            comfort,
            room.t_in_c,
            room.rh_in_pct,
            room.t_mrt_c,
            room.t_out_c,
            room.rh_out_pct,
        );
        let k = &mut self.kpis;
        k.hvac_kwh += hvac_kwh;
        k.mean_comfort += m;
        k.mean_abs_comfort += m.abs();
        k.mean_t_in += room.t_in_c;
        k.mean_rh_in += room.rh_in_pct;
        k.max_rh_in = k.max_rh_in.max(room.rh_in_pct);
        self.slots += 1.0;
        if occupied {
            let w = humidity_ratio(room.t_in_c, room.rh_in_pct / 100.0, self.pressure_pa);
            self.occupied += 1.0;
            self.violations += f64::from(u8::from(m.abs() > 0.5));
            self.humidity_violations +=
                f64::from(u8::from(HumidityLimit::default().is_exceeded(w, room.rh_in_pct)));
        }
    }

    fn finish(self, area: f64) -> Kpis {
        let mut k = self.kpis;
        let n = self.slots.max(1.0);
        k.mean_comfort /= n;
        k.mean_abs_comfort /= n;
        k.mean_t_in /= n;
        k.mean_rh_in /= n;
        k.occupied_violation_share = self.violations / self.occupied.max(1.0);
        k.occupied_humidity_violation_share = self.humidity_violations / self.occupied.max(1.0);
        k.hvac_kwh_per_m2 = k.hvac_kwh / area;
        k
    }
}

/// The room state a slot ends in, as the comfort model and the KPIs read it.
struct Room {
    t_in_c: f64,
    rh_in_pct: f64,
    t_mrt_c: f64,
    t_out_c: f64,
    rh_out_pct: f64,
}

/// KPIs from the state rows of each zone (slot 0 onwards; row k + 1 carries slot k's energy).
fn kpis_from_rows(
    zones: &[Vec<ZoneStateRow>],
    comfort: &dyn ComfortModel,
    area: f64,
    pressure_pa: f64,
) -> Kpis {
    let mut sum = KpiSum::new(pressure_pa);
    for rows in zones {
        for r in rows.iter().skip(1) {
            let room = Room {
                t_in_c: r.t_in_c,
                rh_in_pct: r.rh_in_pct,
                t_mrt_c: r.t_mrt_c,
                t_out_c: r.t_out_c,
                rh_out_pct: r.rh_out_pct,
            };
            sum.add(comfort, &room, r.occupants > 0, r.hvac_kwh);
        }
    }
    sum.finish(area)
}

/// The fixed rule in-process over the same zones and slots; the first zone's per-slot energy.
fn fixed_rule_kpis(
    template: &Environment,
    zones: usize,
    seed: u64,
    slots: u64,
    comfort: &dyn ComfortModel,
    area: f64,
) -> (Kpis, Vec<(f64, f64)>) {
    let sp = SetPoint {
        t_set_c: 24.0,
        rh_set_pct: 60.0,
    };
    let mut sum = KpiSum::new(template.pressure_pa());
    let mut energy = Vec::new();
    for i in 0..zones {
        let mut env = template.with_seed(seed + i as u64);
        env.reset(0);
        for slot in 0..slots {
            let r = env.step(sp);
            let o = r.next;
            let room = Room {
                t_in_c: o.t_in_c,
                rh_in_pct: o.rh_in_pct,
                t_mrt_c: o.t_mrt_c,
                t_out_c: o.t_out_c,
                rh_out_pct: o.rh_out_pct,
            };
            sum.add(comfort, &room, o.occupants > 0, r.hvac_kwh);
            if i == 0 {
                energy.push((slot as f64 / 2.0, r.hvac_kwh));
            }
        }
    }
    (sum.finish(area), energy)
}

fn write_plots(
    out: &Path,
    states: &[ZoneStateRow],
    setpoints: &[bridge::SetpointRow],
    fixed_energy: &[(f64, f64)],
    comfort: &dyn ComfortModel,
) -> anyhow::Result<Vec<PathBuf>> {
    let hour = |slot: i64| slot as f64 / 2.0;
    let blue = RGBColor(31, 119, 180);
    let orange = RGBColor(255, 127, 14);
    let green = RGBColor(44, 160, 44);
    let red = RGBColor(214, 39, 40);
    let t_in: Vec<_> = states.iter().map(|s| (hour(s.slot_idx), s.t_in_c)).collect();
    let t_set: Vec<_> = setpoints.iter().map(|s| (hour(s.slot_idx), s.t_set_c)).collect();
    let rh_in: Vec<_> = states.iter().map(|s| (hour(s.slot_idx), s.rh_in_pct)).collect();
    let rh_set: Vec<_> = setpoints
        .iter()
        .map(|s| (hour(s.slot_idx), s.rh_set_pct))
        .collect();
    let t_out: Vec<_> = states.iter().map(|s| (hour(s.slot_idx), s.t_out_c)).collect();
    let energy: Vec<_> = states
        .iter()
        .skip(1)
        .map(|s| (hour(s.slot_idx - 1), s.hvac_kwh))
        .collect();
    let m: Vec<_> = states
        .iter()
        .map(|s| {
            (
                hour(s.slot_idx),
                sensation(comfort, s.t_in_c, s.rh_in_pct, s.t_mrt_c, s.t_out_c, s.rh_out_pct),
            )
        })
        .collect();
    let paths = vec![
        line_chart(
            &out.join("temperature.png"),
            "zone-001: indoor temperature and DDPG set-point",
            "hour",
            "°C",
            &[
                Series {
                    label: "indoor",
                    points: t_in,
                    color: blue,
                },
                Series {
                    label: "set-point",
                    points: t_set,
                    color: orange,
                },
                Series {
                    label: "outdoor",
                    points: t_out,
                    color: green,
                },
            ],
        )?,
        line_chart(
            &out.join("humidity.png"),
            "zone-001: indoor relative humidity and DDPG set-point",
            "hour",
            "%",
            &[
                Series {
                    label: "indoor",
                    points: rh_in,
                    color: blue,
                },
                Series {
                    label: "set-point",
                    points: rh_set,
                    color: orange,
                },
            ],
        )?,
        line_chart(
            &out.join("energy.png"),
            "zone-001: HVAC electricity per slot",
            "hour",
            "kWh",
            &[
                Series {
                    label: "DDPG",
                    points: energy,
                    color: blue,
                },
                Series {
                    label: "fixed 24 °C / 60 %",
                    points: fixed_energy.to_vec(),
                    color: red,
                },
            ],
        )?,
        line_chart(
            &out.join("comfort.png"),
            "zone-001: comfort value M (network)",
            "hour",
            "sensation",
            &[Series {
                label: "M",
                points: m,
                color: blue,
            }],
        )?,
    ];
    Ok(paths)
}
