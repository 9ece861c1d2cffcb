//! `setpoint train`: trains an agent on the building decision problem and writes its policy (the
//! agent's checkpoint with its hyper-parameters), the problem definition and the training curve.
//! Also the shared options that build the problem, used by `evaluate` and `bench`.

use crate::agent::ddpg::{Ddpg, DdpgConfig};
use crate::agent::dqn::{Dqn, DqnConfig};
use crate::agent::grid::ActionGrid;
use crate::agent::selection::{PolicySelector, SelectionConfig};
use crate::agent::tabular::{Tabular, TabularConfig, TabularRule};
use crate::agent::{Agent, DeviceConfig, LoopTimings, Transition};
use crate::comfort::ComfortModel;
use crate::env::building::{BuildingProblem, BuildingProblemConfig, ComfortSlots, Features};
use crate::env::Environment;
use crate::sim::{BuildingConfig, Weather};
use anyhow::{bail, Context};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// The comfort models this build offers, by name: `pmv` (ISO 7730), `bayesian_net` (the network
/// committed under `models/`, embedded in the binary), or the path of a trained model file.
pub fn comfort_model(name: &str) -> anyhow::Result<Arc<dyn ComfortModel>> {
    use crate::comfort::bayes_net::BayesNet;
    match name {
        "pmv" => Ok(Arc::new(crate::comfort::pmv::Pmv)),
        "bayesian_net" => Ok(Arc::new(crate::comfort::embedded_model()?)),
        path if path.ends_with(".json") => {
            Ok(Arc::new(BayesNet::load(Path::new(path)).with_context(|| {
                format!("while loading the comfort model {path}")
            })?))
        }
        other => bail!(
            "unknown comfort model {other:?}: use pmv, bayesian_net, or the path of a model file (.json)"
        ),
    }
}

/// Options that define the building problem.
#[derive(Debug, Clone, clap::Args)]
pub struct ProblemArgs {
    /// EnergyPlus weather file; the synthetic Singapore year of --seed when absent.
    #[arg(long)]
    pub weather: Option<PathBuf>,
    /// Seed of the weather (synthetic), occupancy, agent and episode draws.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Weight β of electricity in the reward, per kWh.
    #[arg(long)]
    pub beta: Option<f64>,
    /// Comfort threshold D on the sensation scale.
    #[arg(long)]
    pub threshold: Option<f64>,
    /// Count the comfort term in every slot or only in occupied ones.
    #[arg(long, value_enum)]
    pub comfort_slots: Option<ComfortSlots>,
    /// Add the hour of day to the observation.
    #[arg(long)]
    pub hour_feature: bool,
    /// Add the occupants present to the observation.
    #[arg(long)]
    pub occupancy_feature: bool,
    /// Add a perfect forecast of the next N slots' outdoor temperature and humidity.
    #[arg(long, default_value_t = 0)]
    pub forecast_slots: usize,
    /// Temperature set-point bounds "LOW..HIGH", °C.
    #[arg(long, value_parser = parse_range)]
    pub t_set_bounds: Option<(f64, f64)>,
    /// Humidity set-point bounds "LOW..HIGH", %.
    #[arg(long, value_parser = parse_range)]
    pub rh_set_bounds: Option<(f64, f64)>,
    /// Comfort model name.
    #[arg(long, default_value = "pmv")]
    pub comfort: String,
}

fn parse_range(text: &str) -> Result<(f64, f64), String> {
    let (a, b) = text.split_once("..").ok_or("expected LOW..HIGH, e.g. 18..30")?;
    let a = a.trim().parse::<f64>().map_err(|e| e.to_string())?;
    let b = b.trim().parse::<f64>().map_err(|e| e.to_string())?;
    Ok((a, b))
}

/// What `train` writes beside the checkpoint, so `evaluate` rebuilds the same problem.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct ProblemRecord {
    /// The problem definition.
    pub problem: BuildingProblemConfig,
    /// Weather file, or `None` for the synthetic year.
    pub weather: Option<PathBuf>,
    /// Seed used.
    pub seed: u64,
    /// Comfort model name.
    pub comfort: String,
}

/// File name of the [`ProblemRecord`] in a policy directory.
pub const PROBLEM_FILE: &str = "problem.json";

impl ProblemArgs {
    /// The paper's problem (four state features, default bounds and comfort slots) on `weather`
    /// (the synthetic year when `None`), with `beta` and `threshold` left at their defaults when
    /// `None`.
    pub fn paper(
        weather: Option<PathBuf>,
        seed: u64,
        beta: Option<f64>,
        threshold: Option<f64>,
        comfort: &str,
    ) -> Self {
        Self {
            weather,
            seed,
            beta,
            threshold,
            comfort_slots: None,
            hour_feature: false,
            occupancy_feature: false,
            forecast_slots: 0,
            t_set_bounds: None,
            rh_set_bounds: None,
            comfort: comfort.to_owned(),
        }
    }

    /// The problem configuration: defaults, then `base` (a trained policy's), then the flags.
    pub fn problem_config(&self, base: Option<&BuildingProblemConfig>) -> BuildingProblemConfig {
        let mut c = base.cloned().unwrap_or_default();
        if let Some(b) = self.beta {
            c.beta = b;
        }
        if let Some(d) = self.threshold {
            c.threshold = d;
        }
        if let Some(s) = self.comfort_slots {
            c.comfort_slots = s;
        }
        if base.is_none() {
            c.features = Features {
                hour_of_day: self.hour_feature,
                occupancy: self.occupancy_feature,
                forecast_slots: self.forecast_slots,
            };
        }
        if let Some(b) = self.t_set_bounds {
            c.t_set_bounds_c = b;
        }
        if let Some(b) = self.rh_set_bounds {
            c.rh_set_bounds_pct = b;
        }
        c
    }

    /// Builds the problem with a comfort model.
    pub fn build(
        &self,
        config: BuildingProblemConfig,
        comfort: Arc<dyn ComfortModel>,
    ) -> anyhow::Result<BuildingProblem> {
        config.validate()?;
        let weather = match &self.weather {
            Some(path) => Weather::from_epw_file(path)
                .with_context(|| format!("while reading the weather file {}", path.display()))?,
            None => Weather::synthetic(self.seed),
        };
        let building = BuildingConfig::paper_lab();
        let sim = crate::sim::Environment::new(&building, weather, self.seed)
            .context("while building the simulator")?;
        Ok(BuildingProblem::new(sim, comfort, config, self.seed)?)
    }
}

/// The learners `train` knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LearnerKind {
    /// Deep deterministic policy gradient (continuous set-points).
    Ddpg,
    /// Deep Q-network on the set-point grid.
    Dqn,
    /// Tabular Q-learning.
    Qlearning,
    /// Tabular SARSA.
    Sarsa,
}

/// Options of `setpoint train`.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// The learner.
    #[arg(long, value_enum)]
    pub agent: LearnerKind,
    /// Simulated training hours (two slots each).
    #[arg(long, default_value_t = 10_000.0)]
    pub hours: f64,
    /// The problem.
    #[command(flatten)]
    pub problem: ProblemArgs,
    /// JSON file with the agent's hyper-parameters (fields left out keep their defaults).
    #[arg(long)]
    pub agent_config: Option<PathBuf>,
    /// Device of the networks.
    #[arg(long, value_enum, default_value = "cpu")]
    pub device: DeviceArg,
    /// libtorch threads.
    #[arg(long, default_value_t = 1)]
    pub threads: i32,
    /// Policy selection.
    #[command(flatten)]
    pub selection: SelectionArgs,
    /// Continue from the checkpoint in --out.
    #[arg(long)]
    pub resume: bool,
    /// Output directory: policy checkpoint, problem.json, training_curve.csv.
    #[arg(long)]
    pub out: PathBuf,
}

/// Options of policy selection ([`SelectionConfig`]).
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct SelectionArgs {
    /// Score the greedy policy on validation days (training days) after every N episodes and
    /// deploy the best-scoring one; 0 deploys the last iterate.
    #[arg(long, default_value_t = SelectionConfig::on().every_episodes)]
    pub select_every: usize,
    /// The first episode after which the policy is scored.
    #[arg(long, default_value_t = SelectionConfig::default().from_episode)]
    pub select_from: usize,
    /// Validation days scored at each check, spread evenly over the training days.
    #[arg(long, default_value_t = SelectionConfig::default().days)]
    pub select_days: usize,
}

impl From<SelectionConfig> for SelectionArgs {
    fn from(c: SelectionConfig) -> Self {
        Self {
            select_every: c.every_episodes,
            select_from: c.from_episode,
            select_days: c.days,
        }
    }
}

impl From<SelectionArgs> for SelectionConfig {
    fn from(a: SelectionArgs) -> Self {
        Self {
            every_episodes: a.select_every,
            from_episode: a.select_from,
            days: a.select_days,
        }
    }
}

/// Devices selectable on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DeviceArg {
    /// CPU.
    Cpu,
    /// CUDA device 0.
    Cuda,
}

impl From<DeviceArg> for DeviceConfig {
    fn from(d: DeviceArg) -> Self {
        match d {
            DeviceArg::Cpu => DeviceConfig::Cpu,
            DeviceArg::Cuda => DeviceConfig::Cuda,
        }
    }
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> anyhow::Result<T> {
    let text = std::fs::read_to_string(path).with_context(|| format!("while reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("while parsing {}", path.display()))
}

/// Builds a fresh learner for a problem.
pub fn new_learner(
    kind: LearnerKind,
    problem: &BuildingProblem,
    agent_config: Option<&Path>,
    seed: u64,
    device: DeviceConfig,
    threads: i32,
) -> anyhow::Result<Box<dyn Agent>> {
    let obs = problem.observation_bounds();
    Ok(match kind {
        LearnerKind::Ddpg => {
            let mut c: DdpgConfig = agent_config.map(read_json).transpose()?.unwrap_or_default();
            c.seed = seed;
            c.device = device;
            c.num_threads = threads;
            Box::new(Ddpg::new(c, obs, problem.action_bounds())?)
        }
        LearnerKind::Dqn => {
            let mut c: DqnConfig = agent_config.map(read_json).transpose()?.unwrap_or_default();
            c.seed = seed;
            c.device = device;
            c.num_threads = threads;
            Box::new(Dqn::new(c, obs, ActionGrid::paper())?)
        }
        LearnerKind::Qlearning | LearnerKind::Sarsa => {
            let rule = if kind == LearnerKind::Sarsa {
                TabularRule::Sarsa
            } else {
                TabularRule::QLearning
            };
            let mut c = match agent_config {
                Some(p) => read_json::<TabularConfig>(p)?,
                None => TabularConfig::building(rule),
            };
            c.rule = rule;
            c.seed = seed;
            Box::new(Tabular::new(c, obs, ActionGrid::paper())?)
        }
    })
}

/// One row of the training curve.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct EpisodeRecord {
    /// Episode index (1-based, counting resumed runs).
    pub episode: usize,
    /// Slots trained so far.
    pub slots: u64,
    /// Episode return.
    pub episode_return: f64,
    /// Moving average of the last 20 returns.
    pub moving_avg_return: f64,
    /// Exploration scale at the episode's start.
    pub exploration: f64,
    /// HVAC electricity in the episode, kWh.
    pub hvac_kwh: f64,
    /// Mean |sensation| in the episode.
    pub mean_abs_comfort: f64,
}

/// Trains `agent` on `problem` for `slots` slots, reporting each episode to `on_episode` and, when
/// given, letting `selector` score the greedy policy after each episode (the caller then calls
/// [`PolicySelector::finish`]).
pub fn train_on_building(
    problem: &mut BuildingProblem,
    agent: &mut dyn Agent,
    slots: u64,
    start_slots: u64,
    timings: &mut LoopTimings,
    mut selector: Option<&mut PolicySelector>,
    mut on_episode: impl FnMut(&EpisodeRecord),
) {
    let mut done = start_slots;
    let mut recent: std::collections::VecDeque<f64> = Default::default();
    while done < slots {
        let exploration = agent.exploration();
        let mut observation = problem.reset();
        let (mut ret, mut kwh, mut abs_m, mut n) = (0.0, 0.0, 0.0, 0usize);
        loop {
            let t0 = Instant::now();
            let action = agent.act(&observation, true);
            let t1 = Instant::now();
            let step = problem.step(&action);
            let t2 = Instant::now();
            let outcome = problem.last_outcome().copied().expect("stepped");
            done += 1;
            let episode_end = step.done() || done >= slots;
            agent.observe(Transition {
                observation: &observation,
                action: &action,
                reward: step.reward,
                next_observation: &step.observation,
                terminal: step.terminal,
                episode_end,
            });
            let t3 = Instant::now();
            agent.train();
            let t4 = Instant::now();
            timings.steps += 1;
            timings.act += t1 - t0;
            timings.env_step += t2 - t1;
            timings.observe += t3 - t2;
            timings.train += t4 - t3;
            ret += f64::from(step.reward);
            kwh += outcome.report.hvac_kwh;
            abs_m += outcome.sensation.abs();
            n += 1;
            observation = step.observation;
            if episode_end {
                break;
            }
        }
        agent.end_episode();
        if let Some(selector) = selector.as_deref_mut() {
            selector.after_episode(agent);
        }
        recent.push_back(ret);
        if recent.len() > 20 {
            recent.pop_front();
        }
        on_episode(&EpisodeRecord {
            episode: agent.episodes_done(),
            slots: done,
            episode_return: ret,
            moving_avg_return: recent.iter().sum::<f64>() / recent.len() as f64,
            exploration,
            hvac_kwh: kwh,
            mean_abs_comfort: abs_m / n.max(1) as f64,
        });
    }
}

impl TrainArgs {
    /// Runs `train` with the comfort model named by `--comfort`.
    pub fn run(self) -> anyhow::Result<()> {
        let comfort = comfort_model(&self.problem.comfort)?;
        self.run_with(comfort)
    }

    /// Runs `train` with a given comfort model.
    pub fn run_with(self, comfort: Arc<dyn ComfortModel>) -> anyhow::Result<()> {
        if !(self.hours > 0.0 && self.hours.is_finite()) {
            bail!("--hours must be a positive number of hours, got {}", self.hours);
        }
        let slots = (self.hours * 2.0).round() as u64;
        let selection = SelectionConfig::from(self.selection);
        if let Err(e) = selection.validate() {
            bail!("{e}");
        }
        let config = self.problem.problem_config(None);
        let mut problem = self.problem.build(config.clone(), comfort)?;
        let mut agent = if self.resume {
            let agent = crate::agent::load_agent(&self.out).with_context(|| {
                format!("while loading the checkpoint to resume in {}", self.out.display())
            })?;
            tracing::info!(episodes = agent.episodes_done(), "resuming");
            agent
        } else {
            new_learner(
                self.agent,
                &problem,
                self.agent_config.as_deref(),
                self.problem.seed,
                self.device.into(),
                self.threads,
            )?
        };
        std::fs::create_dir_all(&self.out)
            .with_context(|| format!("while creating {}", self.out.display()))?;
        let record = ProblemRecord {
            problem: config,
            weather: self.problem.weather.clone(),
            seed: self.problem.seed,
            comfort: self.problem.comfort.clone(),
        };
        std::fs::write(
            self.out.join(PROBLEM_FILE),
            serde_json::to_string_pretty(&record)?,
        )?;
        let curve_path = self.out.join("training_curve.csv");
        let start_slots = if self.resume {
            (agent.episodes_done() * problem.config().episode_slots) as u64
        } else {
            0
        };
        let mut curve = std::fs::OpenOptions::new()
            .create(true)
            .append(self.resume)
            .write(true)
            .truncate(!self.resume)
            .open(&curve_path)
            .with_context(|| format!("while opening {}", curve_path.display()))?;
        if !self.resume {
            writeln!(
                curve,
                "episode,slots,episode_return,moving_avg_return,exploration,hvac_kwh,mean_abs_comfort"
            )?;
        }
        let bar = indicatif::ProgressBar::new(slots);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} slots {msg}")
                .expect("static template"),
        );
        bar.set_position(start_slots);
        let started = Instant::now();
        let mut timings = LoopTimings::default();
        let mut write_error = None;
        let mut selector = selection
            .is_on()
            .then(|| PolicySelector::new(selection, &problem));
        train_on_building(
            &mut problem,
            agent.as_mut(),
            slots,
            start_slots,
            &mut timings,
            selector.as_mut(),
            |r| {
                let rate = (r.slots - start_slots) as f64 / started.elapsed().as_secs_f64().max(1e-9);
                bar.set_position(r.slots);
                bar.set_message(format!(
                    "episode {} | avg reward {:.2} | noise {:.2} | {rate:.0} slots/s",
                    r.episode, r.moving_avg_return, r.exploration
                ));
                if let Err(e) = writeln!(
                    curve,
                    "{},{},{:.6},{:.6},{:.4},{:.4},{:.4}",
                    r.episode,
                    r.slots,
                    r.episode_return,
                    r.moving_avg_return,
                    r.exploration,
                    r.hvac_kwh,
                    r.mean_abs_comfort
                ) {
                    write_error.get_or_insert(e);
                }
            },
        );
        bar.finish_and_clear();
        if let Some(e) = write_error {
            return Err(e).context("while writing the training curve");
        }
        if let Some(selector) = selector.as_mut() {
            selector.finish(agent.as_mut());
            write_selection(&self.out.join(SELECTION_FILE), selector)?;
        }
        agent
            .save(&self.out)
            .with_context(|| format!("while saving the policy into {}", self.out.display()))?;
        tracing::info!(
            slots,
            seconds = started.elapsed().as_secs_f64(),
            out = %self.out.display(),
            "training finished"
        );
        Ok(())
    }
}

/// File name of the policy-selection record in a policy directory.
pub const SELECTION_FILE: &str = "selection.json";

/// Writes what a finished selector did: its settings, the validation days, every check and the
/// chosen one.
pub fn write_selection(path: &Path, selector: &PolicySelector) -> anyhow::Result<()> {
    let record = serde_json::json!({
        "config": selector.config(),
        "validation_days": selector.days(),
        "checks": selector.checks(),
        "chosen": selector.best(),
    });
    std::fs::write(path, serde_json::to_string_pretty(&record)?)
        .with_context(|| format!("while writing {}", path.display()))
}

/// Times DDPG with the paper's settings on `slots` building slots, with the comfort model named
/// "pmv"; `None` (with a warning) where this build has no comfort model.
pub fn bench_building(
    slots: usize,
    seed: u64,
    threads: i32,
) -> anyhow::Result<Option<super::bench::RunTiming>> {
    match comfort_model("pmv") {
        Ok(model) => bench_building_with(slots, seed, threads, model).map(Some),
        Err(e) => {
            tracing::warn!("skipping the building benchmark: {e:#}");
            Ok(None)
        }
    }
}

/// Times DDPG with the paper's settings on `slots` building slots with a given comfort model.
pub fn bench_building_with(
    slots: usize,
    seed: u64,
    threads: i32,
    comfort: Arc<dyn ComfortModel>,
) -> anyhow::Result<super::bench::RunTiming> {
    let args = ProblemArgs::paper(None, seed, None, None, comfort.name());
    let mut problem = args.build(args.problem_config(None), comfort)?;
    let config = DdpgConfig {
        seed,
        num_threads: threads,
        ..DdpgConfig::default()
    };
    let mut agent = Ddpg::new(config, problem.observation_bounds(), problem.action_bounds())?;
    let mut timings = LoopTimings::default();
    let started = Instant::now();
    train_on_building(
        &mut problem,
        &mut agent,
        slots as u64,
        0,
        &mut timings,
        None,
        |_| {},
    );
    let wall_s = started.elapsed().as_secs_f64();
    Ok(super::bench::run_timing(wall_s, &timings, &agent.timings(), None))
}
