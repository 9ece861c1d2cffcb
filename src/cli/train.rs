//! `setpoint train`: trains an agent on the building decision problem into a policy directory
//! ([`crate::train::PolicyDir`]), in the RC model or (`--engine energyplus`, fine-tuning a policy
//! with `--init-from`) in EnergyPlus. Also the shared options that define the problem, used by
//! `evaluate`, `bench` and `demo`.

use super::engine::{EnergyPlusSetup, EngineArgs};
use crate::agent::selection::SelectionConfig;
use crate::agent::DeviceConfig;
use crate::comfort::ComfortModel;
use crate::env::building::{
    BuildingProblemConfig, ComfortSlots, EpisodeStart, Features, REALISTIC_HUMIDITY_WEIGHT,
};
use crate::sim::env::slots_in_hours;
use crate::train::{AgentConfig, LearnerKind, PolicyDir, ProblemSpec, Trainer};
use anyhow::{bail, Context};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

/// Options that define the building problem.
#[derive(Debug, Clone, clap::Args)]
pub struct ProblemArgs {
    /// EnergyPlus weather file; the synthetic Singapore year of --seed when absent.
    #[arg(long)]
    pub weather: Option<PathBuf>,
    /// RC building TOML (for example one `setpoint-sim calibrate` wrote); the policy's building
    /// with --policy or --init-from, else the paper's lab. It is stored whole in problem.json.
    #[arg(long)]
    pub building: Option<PathBuf>,
    /// Seed of the weather (synthetic), occupancy, agent and episode draws; 0 when absent. With
    /// --init-from, a seed given here also restarts the learner's own draws (exploration, replay
    /// sampling), which otherwise continue from the checkpoint's.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Weight β of electricity in the reward, per kWh.
    #[arg(long)]
    pub beta: Option<f64>,
    /// Comfort threshold D on the sensation scale.
    #[arg(long)]
    pub threshold: Option<f64>,
    /// Count the comfort term in every slot or only in occupied ones.
    #[arg(long, value_enum)]
    pub comfort_slots: Option<ComfortSlots>,
    /// Weight of the comfort violation (the sensation's excess beyond ±D) in the reward; 1 by
    /// default.
    #[arg(long)]
    pub comfort_weight: Option<f64>,
    /// Weight of the humidity-limit violation in the reward of occupied slots; by default 0 in
    /// the paper's formulation and 10 with --comfort-slots occupied.
    #[arg(long)]
    pub humidity_weight: Option<f64>,
    /// Give the learners an HVAC switch (a third action component that turns the HVAC off, as a
    /// set-back schedule does): by default false in the paper's formulation and true with
    /// --comfort-slots occupied.
    #[arg(long, value_name = "BOOL")]
    pub hvac_off_action: Option<bool>,
    /// Add the hour of day to the observation.
    #[arg(long)]
    pub hour_feature: bool,
    /// Add the occupants present to the observation.
    #[arg(long)]
    pub occupancy_feature: bool,
    /// Add whether the day is a working day of the occupancy schedule to the observation (on by
    /// default with --comfort-slots occupied, which the optimal start of the set-back rule needs).
    #[arg(long)]
    pub workday_feature: bool,
    /// Add the mean radiant temperature to the observation (`t_mrt_c` of the bridge's zone
    /// state, a globe thermometer in a building).
    #[arg(long)]
    pub radiant_feature: bool,
    /// Add a perfect forecast of the next N slots' outdoor temperature and humidity.
    #[arg(long, default_value_t = 0)]
    pub forecast_slots: usize,
    /// Temperature set-point bounds "LOW..HIGH", °C.
    #[arg(long, value_parser = parse_range)]
    pub t_set_bounds: Option<(f64, f64)>,
    /// Humidity set-point bounds "LOW..HIGH", %.
    #[arg(long, value_parser = parse_range)]
    pub rh_set_bounds: Option<(f64, f64)>,
    /// The zone at the start of an episode: `initial` (26 °C air and mass, 60 % RH) or
    /// `held-day-before` (as a day at 24 °C / 60 % leaves it, as EnergyPlus episodes start;
    /// consecutive test days continue); a policy's own by default, else `initial`.
    #[arg(long, value_enum)]
    pub episode_start: Option<EpisodeStart>,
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

impl ProblemArgs {
    /// The seed of the run: `--seed`, 0 when absent.
    pub fn seed(&self) -> u64 {
        self.seed.unwrap_or(0)
    }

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
            building: None,
            seed: Some(seed),
            beta,
            threshold,
            comfort_slots: None,
            comfort_weight: None,
            humidity_weight: None,
            hvac_off_action: None,
            hour_feature: false,
            occupancy_feature: false,
            workday_feature: false,
            radiant_feature: false,
            forecast_slots: 0,
            t_set_bounds: None,
            rh_set_bounds: None,
            episode_start: None,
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
            if base.is_none() && s == ComfortSlots::Occupied {
                c.humidity_weight = REALISTIC_HUMIDITY_WEIGHT;
                c.enforce_humidity_limit = true;
                c.hvac_off_action = true;
            }
        }
        if let Some(w) = self.comfort_weight {
            c.comfort_weight = w;
        }
        if let Some(w) = self.humidity_weight {
            c.humidity_weight = w;
        }
        if base.is_none() {
            if let Some(off) = self.hvac_off_action {
                c.hvac_off_action = off;
            }
        }
        if base.is_none() {
            c.features = Features {
                hour_of_day: self.hour_feature,
                occupancy: self.occupancy_feature,
                workday: self.workday_feature || self.comfort_slots == Some(ComfortSlots::Occupied),
                radiant_temperature: self.radiant_feature,
                forecast_slots: self.forecast_slots,
            };
        }
        if let Some(b) = self.t_set_bounds {
            c.t_set_bounds_c = b;
        }
        if let Some(b) = self.rh_set_bounds {
            c.rh_set_bounds_pct = b;
        }
        if let Some(start) = self.episode_start {
            c.episode_start = start;
        }
        c
    }

    /// The problem specification of a configuration with these options' weather, seed, comfort
    /// model and building (`--building`, else `base`'s: a trained policy's).
    pub fn spec(
        &self,
        config: BuildingProblemConfig,
        base: Option<&ProblemSpec>,
    ) -> anyhow::Result<ProblemSpec> {
        let building = match &self.building {
            Some(path) => Some(
                crate::sim::BuildingConfig::from_file(path)
                    .with_context(|| format!("while reading --building {}", path.display()))?,
            ),
            None => base.and_then(|b| b.building.clone()),
        };
        Ok(ProblemSpec {
            problem: config,
            weather: self.weather.clone(),
            seed: self.seed(),
            comfort: self.comfort.clone(),
            building,
        })
    }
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
    /// JSON file with the agent's hyper-parameters, at any depth (`{"noise": {"sigma_end": 0.05}}`);
    /// fields left out keep their defaults.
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
    /// Start from the policy in this directory (a `setpoint train` output), on its problem, and
    /// train it for --hours more: fine-tuning, e.g. in EnergyPlus a policy trained on the RC model.
    #[arg(long, conflicts_with = "resume")]
    pub init_from: Option<PathBuf>,
    /// With --init-from, what the fine-tuning does with the demonstrations the policy was taught
    /// from (`--demonstrations`): `drop` them, so that it learns from the new engine's
    /// transitions alone, or `keep` them a share of every mini-batch, with the
    /// behaviour-cloning term.
    #[arg(long, value_enum, default_value = "drop", requires = "init_from")]
    pub tune_demonstrations: crate::train::demonstrations::InTuning,
    /// Learning from demonstrations.
    #[command(flatten)]
    pub demonstrations: DemonstrationArgs,
    /// The building engine.
    #[command(flatten)]
    pub engine: EngineArgs,
}

/// Options of learning from demonstrations ([`crate::train::demonstrations`]).
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct DemonstrationArgs {
    /// Start DDPG from the mpc's days on the training days (DDPG from demonstrations,
    /// docs/agents.md): the planner with a perfect model and weather forecast that knows the
    /// occupants present now and only the schedule of those to come, warm-started from the
    /// set-back rule. Needs a problem with the HVAC switch.
    #[arg(long, value_enum, conflicts_with_all = ["resume", "init_from"])]
    pub demonstrations: Option<Demonstrator>,
    /// Futures of drawn occupants each plan of the demonstrating mpc is scored over.
    #[arg(long, default_value_t = crate::train::demonstrations::FUTURES as u64,
          value_parser = clap::value_parser!(u64).range(1..=1024))]
    pub demonstration_futures: u64,
    /// Slots' worth of updates on the demonstrations alone before the first training slot (with
    /// DDPG's `updates_per_step` updates each).
    #[arg(long, default_value_t = crate::train::demonstrations::PRETRAIN_SLOTS)]
    pub pretrain_slots: usize,
}

/// Who demonstrates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Demonstrator {
    /// The model-predictive controller of `setpoint evaluate --agent mpc`.
    Mpc,
}

impl Default for DemonstrationArgs {
    /// No demonstrations.
    fn default() -> Self {
        Self {
            demonstrations: None,
            demonstration_futures: crate::train::demonstrations::FUTURES as u64,
            pretrain_slots: crate::train::demonstrations::PRETRAIN_SLOTS,
        }
    }
}

impl DemonstrationArgs {
    /// Records the demonstrations on `problem`'s training days and teaches them to `agent`, when
    /// asked for.
    pub fn teach(
        &self,
        problem: &crate::env::building::BuildingProblem,
        agent: &mut dyn crate::agent::Agent,
        seed: u64,
    ) -> anyhow::Result<()> {
        use crate::train::demonstrations;
        if self.demonstrations.is_none() {
            return Ok(());
        }
        let planner = crate::agent::oracle::OracleConfig {
            seed,
            ..crate::agent::oracle::OracleConfig::default()
        };
        let days = problem.config().layout.train_days().len();
        let bar = indicatif::ProgressBar::new(days as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "demonstrations (mpc) {bar:30} {pos}/{len} training days, {elapsed} (eta {eta})",
            )
            .expect("static template"),
        );
        let taught = demonstrations::teach_from_mpc(
            problem,
            &planner,
            self.demonstration_futures as usize,
            self.pretrain_slots,
            agent,
            || bar.inc(1),
        );
        bar.finish_and_clear();
        let transitions = taught?;
        tracing::info!(
            transitions,
            pretrain_slots = self.pretrain_slots,
            "demonstrations taught"
        );
        Ok(())
    }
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

impl TrainArgs {
    /// DDPG with policy selection on the demo's problem (the paper's defaults on the synthetic
    /// year of `seed`, the committed comfort network as Φ): the policy `setpoint demo` and
    /// `setpoint bench service` serve when none is given.
    pub fn demo_ddpg(hours: f64, seed: u64, out: PathBuf) -> Self {
        Self {
            agent: LearnerKind::Ddpg,
            hours,
            problem: ProblemArgs::paper(None, seed, None, None, "bayesian_net"),
            agent_config: None,
            selection: SelectionConfig::on().into(),
            device: DeviceArg::Cpu,
            threads: 1,
            resume: false,
            out,
            init_from: None,
            tune_demonstrations: Default::default(),
            demonstrations: DemonstrationArgs::default(),
            engine: EngineArgs::default(),
        }
    }

    /// Runs `train` with the comfort model named by `--comfort` (the initial policy's with
    /// `--init-from`).
    pub fn run(self) -> anyhow::Result<()> {
        let name = match self.init_record()? {
            Some(record) => record.comfort,
            None => self.problem.comfort.clone(),
        };
        let comfort = crate::comfort::by_name(&name)?;
        self.run_with(comfort)
    }

    /// The problem of the `--init-from` policy, when there is one.
    fn init_record(&self) -> anyhow::Result<Option<ProblemSpec>> {
        match &self.init_from {
            Some(dir) => PolicyDir::new(dir).read_problem_if_present(),
            None => Ok(None),
        }
    }

    /// Runs `train` with a given comfort model.
    pub fn run_with(self, comfort: Arc<dyn ComfortModel>) -> anyhow::Result<()> {
        if !(self.hours > 0.0 && self.hours.is_finite()) {
            bail!("--hours must be a positive number of hours, got {}", self.hours);
        }
        let slots = slots_in_hours(self.hours);
        let selection = SelectionConfig::from(self.selection);
        if let Err(e) = selection.validate() {
            bail!("{e}");
        }
        if self.demonstrations.demonstrations.is_some() && self.agent != LearnerKind::Ddpg {
            bail!(
                "--demonstrations teaches ddpg, which learns from them; --agent {} does not",
                self.agent.name()
            );
        }
        if self.engine.is_energyplus() || self.init_from.is_some() {
            if self.demonstrations.demonstrations.is_some() {
                bail!("--demonstrations trains a fresh policy on the RC model; it does not combine with --init-from or --engine energyplus");
            }
            return self.fine_tune(comfort, slots, selection);
        }
        let spec = self.problem.spec(self.problem.problem_config(None), None)?;
        let problem = spec.build(comfort)?;
        let out = PolicyDir::new(&self.out);
        let agent = if self.resume {
            let agent = out.load_agent().with_context(|| {
                format!("while loading the checkpoint to resume in {}", self.out.display())
            })?;
            tracing::info!(episodes = agent.episodes_done(), "resuming");
            agent
        } else {
            let mut agent = AgentConfig::load(self.agent, self.agent_config.as_deref())?
                .for_run(self.problem.seed(), self.device.into(), self.threads)
                .build(&problem)?;
            self.demonstrations
                .teach(&problem, agent.as_mut(), self.problem.seed())?;
            agent
        };
        let mut trainer = Trainer::new(problem, agent, slots, selection).writing_to(out, &spec)?;
        let start_slots = trainer.start_slots();
        let started = Instant::now();
        let bar = ProgressBar::new(slots, start_slots, started);
        let result = trainer.run(|r| bar.episode(r, true));
        bar.finish();
        result?;
        trainer.finish_evaluated()?;
        tracing::info!(
            slots,
            seconds = started.elapsed().as_secs_f64(),
            out = %self.out.display(),
            "training finished"
        );
        Ok(())
    }
}

impl TrainArgs {
    /// `--init-from` and `--engine energyplus`: the policy of `--init-from` (a fresh agent without
    /// it, a resumed one with `--resume`) trained for `slots` more slots on its own problem, in
    /// the engine asked for. In EnergyPlus the training days are swept in calendar order in one
    /// run ([`crate::env::energyplus`]); policy selection plays its validation days in the same
    /// engine.
    fn fine_tune(
        self,
        comfort: Arc<dyn ComfortModel>,
        slots: u64,
        selection: SelectionConfig,
    ) -> anyhow::Result<()> {
        let record = self.init_record()?;
        let config = self.problem.problem_config(record.as_ref().map(|r| &r.problem));
        let spec = self.problem.spec(config, record.as_ref())?;
        let out = PolicyDir::new(&self.out);
        let load = |dir: &PathBuf, what: &str| {
            PolicyDir::new(dir)
                .load_agent()
                .with_context(|| format!("while loading the policy to {what} in {}", dir.display()))
        };
        let agent = match (&self.init_from, self.resume) {
            (Some(dir), _) => {
                let mut agent = load(dir, "fine-tune")?;
                crate::train::demonstrations::ready_for_tuning(agent.as_mut(), self.tune_demonstrations);
                if let Some(seed) = self.problem.seed {
                    agent.reseed(seed);
                }
                Some(agent)
            }
            (None, true) => Some(load(&self.out, "resume")?),
            (None, false) => None,
        };
        if let Some(agent) = &agent {
            if agent.name() != self.agent.name() {
                bail!(
                    "the policy to start from is {}, not --agent {}",
                    agent.name(),
                    self.agent.name()
                );
            }
        }
        let started = Instant::now();
        if self.engine.is_energyplus() {
            let EnergyPlusSetup {
                problem,
                spec,
                scratch,
            } = self.engine.energyplus_problem(&spec, comfort)?;
            let agent = match agent {
                Some(agent) => agent,
                None => self.fresh_agent(problem.definition())?,
            };
            self.train_for(problem, agent, &spec, slots, selection)?;
            drop(scratch);
        } else {
            let problem = spec.build(comfort)?;
            let agent = match agent {
                Some(agent) => agent,
                None => self.fresh_agent(&problem)?,
            };
            self.train_for(problem, agent, &spec, slots, selection)?;
        }
        tracing::info!(
            slots,
            engine = ?self.engine.engine,
            seconds = started.elapsed().as_secs_f64(),
            out = %out.path().display(),
            "training finished"
        );
        Ok(())
    }

    fn fresh_agent(
        &self,
        problem: &crate::env::building::BuildingProblem,
    ) -> anyhow::Result<Box<dyn crate::agent::Agent>> {
        Ok(AgentConfig::load(self.agent, self.agent_config.as_deref())?
            .for_run(self.problem.seed(), self.device.into(), self.threads)
            .build(problem)?)
    }

    /// Trains `agent` for `slots` more slots (counted from the episodes it has done) into `--out`.
    fn train_for<P: crate::train::TrainingProblem>(
        &self,
        problem: P,
        agent: Box<dyn crate::agent::Agent>,
        spec: &ProblemSpec,
        slots: u64,
        selection: SelectionConfig,
    ) -> anyhow::Result<()> {
        let start_slots = (agent.episodes_done() * spec.problem.episode_slots) as u64;
        let total = if self.resume { slots } else { start_slots + slots };
        let mut trainer =
            Trainer::new(problem, agent, total, selection).writing_to(PolicyDir::new(&self.out), spec)?;
        let started = Instant::now();
        let bar = ProgressBar::new(total, start_slots, started);
        let result = trainer.run(|r| bar.episode(r, false));
        bar.finish();
        result?;
        trainer.finish()?;
        Ok(())
    }
}

/// The progress bar of a training run: slots done, the episode, its moving average reward (and
/// exploration noise, where the learner anneals one) and the rate since the run started.
struct ProgressBar {
    bar: indicatif::ProgressBar,
    start_slots: u64,
    started: Instant,
}

impl ProgressBar {
    fn new(total: u64, start_slots: u64, started: Instant) -> Self {
        let bar = indicatif::ProgressBar::new(total);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} slots {msg}")
                .expect("static template"),
        );
        bar.set_position(start_slots);
        Self {
            bar,
            start_slots,
            started,
        }
    }

    fn episode(&self, r: &crate::train::EpisodeRecord, noise: bool) {
        let rate = (r.slots - self.start_slots) as f64 / self.started.elapsed().as_secs_f64().max(1e-9);
        self.bar.set_position(r.slots);
        let noise = if noise {
            format!(" | noise {:.2}", r.exploration)
        } else {
            String::new()
        };
        self.bar.set_message(format!(
            "episode {} | avg reward {:.2}{noise} | {rate:.0} slots/s",
            r.episode, r.moving_avg_return
        ));
    }

    fn finish(self) {
        self.bar.finish_and_clear();
    }
}
