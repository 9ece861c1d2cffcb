//! Parser fuzzing: property tests (proptest, seeded) that feed arbitrary bytes and mutations of
//! valid files to every reader of untrusted input: the EPW weather reader, the comfort CSV reader
//! (plain and gzip), the building TOML loader, the comfort model JSON loader and the agent
//! checkpoint readers (tabular, DQN, DDPG). Each must answer `Ok` or a clear error: no panic, no
//! hang, no allocation beyond its input bound. `SETPOINT_FUZZ_CASES` sets the cases per target
//! (CI runs the default; run longer by hand) and `SETPOINT_FUZZ_SEED` the seed.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use setpoint::agent::ddpg::{Ddpg, DdpgConfig};
use setpoint::agent::dqn::{Dqn, DqnConfig};
use setpoint::agent::grid::ActionGrid;
use setpoint::agent::tabular::{Tabular, TabularConfig, TabularRule};
use setpoint::agent::Agent;
use setpoint::comfort::{dataset, BayesNet};
use setpoint::env::Bounds;
use setpoint::sim::weather::epw;
use setpoint::sim::BuildingConfig;

/// Cases per target: `SETPOINT_FUZZ_CASES`, 64 by default (each target runs in seconds).
fn cases() -> u32 {
    std::env::var("SETPOINT_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(64)
}

fn seed() -> u64 {
    std::env::var("SETPOINT_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(19)
}

/// One edit of a valid input.
#[derive(Debug, Clone)]
enum Mutation {
    /// Flip one bit of the byte at a position.
    Flip(usize, u8),
    /// Insert bytes at a position.
    Insert(usize, Vec<u8>),
    /// Remove up to n bytes from a position.
    Remove(usize, usize),
    /// Cut the input at a position.
    Truncate(usize),
    /// Copy a chunk (from, length) over another position.
    Splice(usize, usize, usize),
    /// Write a number's text at a position: huge, negative, NaN-like, or a length that lies.
    Number(usize, &'static str),
}

const NUMBERS: [&str; 10] = [
    "1e308",
    "-1e308",
    "NaN",
    "inf",
    "-0",
    "18446744073709551615",
    "4294967296",
    "-1",
    "0",
    "1e-320",
];

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), 0u8..8).prop_map(|(i, b)| Mutation::Flip(i, b)),
        (any::<usize>(), prop::collection::vec(any::<u8>(), 1..16)).prop_map(|(i, v)| Mutation::Insert(i, v)),
        (any::<usize>(), 1usize..64).prop_map(|(i, n)| Mutation::Remove(i, n)),
        any::<usize>().prop_map(Mutation::Truncate),
        (any::<usize>(), 1usize..256, any::<usize>()).prop_map(|(f, n, t)| Mutation::Splice(f, n, t)),
        (any::<usize>(), prop::sample::select(NUMBERS.to_vec())).prop_map(|(i, s)| Mutation::Number(i, s)),
    ]
}

fn apply(seed: &[u8], mutations: &[Mutation]) -> Vec<u8> {
    let mut out = seed.to_vec();
    for m in mutations {
        let at = |i: usize, len: usize| if len == 0 { 0 } else { i % len };
        match m {
            Mutation::Flip(i, bit) => {
                if !out.is_empty() {
                    let i = at(*i, out.len());
                    out[i] ^= 1 << bit;
                }
            }
            Mutation::Insert(i, bytes) => {
                let i = at(*i, out.len() + 1);
                out.splice(i..i, bytes.iter().copied());
            }
            Mutation::Remove(i, n) => {
                let i = at(*i, out.len());
                let end = (i + n).min(out.len());
                out.drain(i..end);
            }
            Mutation::Truncate(i) => out.truncate(at(*i, out.len() + 1)),
            Mutation::Splice(from, n, to) => {
                if !out.is_empty() {
                    let from = at(*from, out.len());
                    let chunk: Vec<u8> = out[from..(from + n).min(out.len())].to_vec();
                    let to = at(*to, out.len());
                    let end = (to + chunk.len()).min(out.len());
                    out.splice(to..end, chunk);
                }
            }
            Mutation::Number(i, text) => {
                let i = at(*i, out.len() + 1);
                let end = (i + text.len()).min(out.len());
                out.splice(i..end, text.bytes());
            }
        }
    }
    out
}

/// Arbitrary bytes (a quarter of the cases) or a valid input with one to eight edits.
fn inputs(seed: Vec<u8>) -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        1 => prop::collection::vec(any::<u8>(), 0..4096),
        3 => prop::collection::vec(mutation(), 1..8).prop_map(move |m| apply(&seed, &m)),
    ]
}

/// Runs `check` on `cases()` inputs derived from `seed`; a panic fails the test with the
/// (shrunk) input. Returns the cases run and how many were accepted.
fn fuzz(name: &str, seed: Vec<u8>, check: impl Fn(&[u8]) -> bool) -> (u32, u32) {
    let config = Config {
        cases: cases(),
        failure_persistence: None,
        ..Config::default()
    };
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&self::seed().to_le_bytes());
    key[8..8 + name.len().min(24)].copy_from_slice(&name.as_bytes()[..name.len().min(24)]);
    let mut runner = TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &key));
    let (ran, accepted) = (AtomicU32::new(0), AtomicU32::new(0));
    let result = runner.run(&inputs(seed), |bytes| {
        ran.fetch_add(1, Ordering::Relaxed);
        if check(&bytes) {
            accepted.fetch_add(1, Ordering::Relaxed);
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("fuzz {name}: {e}");
    }
    let (ran, accepted) = (ran.into_inner(), accepted.into_inner());
    println!("fuzz {name}: {ran} inputs (shrinking included), {accepted} accepted, no panic");
    (ran, accepted)
}

/// Writes `bytes` to `name` in a fresh directory.
fn file_with(bytes: &[u8], name: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    (dir, path)
}

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// A valid year of EPW text: the header and 8760 identical hours.
fn epw_year() -> String {
    let mut text = String::from(
        "LOCATION,SINGAPORE,-,SGP,IWEC Data,486980,1.37,103.98,8.0,16.0\n\
         DESIGN CONDITIONS,0\nTYPICAL/EXTREME PERIODS,0\nGROUND TEMPERATURES,0\n\
         HOLIDAYS/DAYLIGHT SAVINGS,No,0,0,0\nCOMMENTS 1,x\nCOMMENTS 2,x\n\
         DATA PERIODS,1,1,Data,Sunday, 1/ 1,12/31\n",
    );
    for _ in 0..8760 {
        text.push_str(
            "1989,1,1,1,60,A,24.7,23.6,94,100900,0,1415,387,0,0,0,0,0,0,0,180,3.2,9,1,16.0,77777,9,\
             999999999,0,0.16,0,88,0,0,0\n",
        );
    }
    text
}

#[test]
fn the_epw_reader_never_panics_on_arbitrary_or_mutated_bytes() {
    let year = epw_year();
    assert!(epw::parse(&year, "seed.epw").is_ok());
    fuzz("epw", year.into_bytes(), |bytes| {
        epw::parse(&String::from_utf8_lossy(bytes), "fuzz.epw").is_ok()
    });
}

fn comfort_csv() -> Vec<u8> {
    let mut text = String::from("building_id,ta,tr,rh,vel,met,clo,thermal_sensation,t_out,rh_out\n");
    for i in 0..24 {
        let t = 20.0 + i as f64 * 0.4;
        text.push_str(&format!(
            "{},{t},{t},{},0.1,1.1,0.6,{},{},70\n",
            i % 3,
            40 + i,
            (i % 7) as f64 - 3.0,
            25.0 + i as f64 * 0.2
        ));
    }
    text.into_bytes()
}

fn gzip(bytes: &[u8]) -> Vec<u8> {
    use std::io::Write;
    let mut encoder = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    encoder.write_all(bytes).unwrap();
    encoder.finish().unwrap()
}

#[test]
fn the_comfort_csv_reader_never_panics_on_arbitrary_or_mutated_bytes() {
    let csv = comfort_csv();
    for (name, seed) in [("comfort-csv", csv.clone()), ("comfort-csv-gz", gzip(&csv))] {
        let (_dir, path) = file_with(&seed, "seed.csv");
        assert_eq!(dataset::load(&path).unwrap().records.len(), 24, "{name}");
        fuzz(name, seed, |bytes| {
            let (_dir, path) = file_with(bytes, "fuzz.csv");
            dataset::load(&path).is_ok()
        });
    }
}

#[test]
fn a_gzip_bomb_is_refused_before_it_fills_memory() {
    use std::io::Write;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bomb.csv.gz");
    let file = std::fs::File::create(&path).unwrap();
    let mut encoder = flate2::write::GzEncoder::new(file, flate2::Compression::fast());
    encoder.write_all(b"building_id,ta\n").unwrap();
    let zeros = vec![b'0'; 1 << 20];
    for _ in 0..(dataset::MAX_DECODED_BYTES >> 20) + 1 {
        encoder.write_all(&zeros).unwrap();
    }
    encoder.finish().unwrap();
    let error = dataset::load(&path).unwrap_err().to_string();
    assert!(error.contains("larger than"), "{error}");
}

#[test]
fn the_building_toml_loader_never_panics_on_arbitrary_or_mutated_bytes() {
    let seed = std::fs::read(repo("simulator/buildings/paper_lab.toml")).unwrap();
    fuzz("building-toml", seed, |bytes| {
        BuildingConfig::from_toml_str(&String::from_utf8_lossy(bytes), "fuzz.toml").is_ok()
    });
}

#[test]
fn the_comfort_model_loader_never_panics_on_arbitrary_or_mutated_bytes() {
    let seed = std::fs::read(repo("models/comfort_bayes_net.json")).unwrap();
    fuzz("comfort-model-json", seed, |bytes| {
        BayesNet::from_json(&String::from_utf8_lossy(bytes), Path::new("fuzz.json")).is_ok()
    });
}

/// Checkpoint directories of each agent kind, small.
fn checkpoints() -> Vec<(&'static str, tempfile::TempDir)> {
    let bounds = Bounds::new(vec![0.0, 0.0], vec![1.0, 1.0]);
    let grid = ActionGrid::stepped(&[(0.0, 1.0, 0.5)]);
    let mut out = Vec::new();
    let save = |agent: &dyn Agent| {
        let dir = tempfile::tempdir().unwrap();
        agent.save(dir.path()).unwrap();
        dir
    };
    let mut tabular = TabularConfig::building(TabularRule::QLearning);
    tabular.bins_per_dim = 3;
    let tabular = Tabular::new(tabular, bounds.clone(), grid.clone()).unwrap();
    out.push(("tabular", save(&tabular)));
    let dqn = DqnConfig {
        hidden: vec![4],
        replay_capacity: 64,
        batch_size: 8,
        ..DqnConfig::default()
    };
    out.push(("dqn", save(&Dqn::new(dqn, bounds.clone(), grid).unwrap())));
    let ddpg = DdpgConfig {
        hidden: vec![4],
        replay_capacity: 64,
        batch_size: 8,
        ..DdpgConfig::pendulum()
    };
    let action = Bounds::new(vec![-1.0], vec![1.0]);
    out.push(("ddpg", save(&Ddpg::new(ddpg, bounds, action).unwrap())));
    out
}

fn copy_dir(from: &Path, to: &Path) {
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), to.join(entry.file_name())).unwrap();
    }
}

#[test]
fn the_checkpoint_readers_never_panic_on_arbitrary_or_mutated_files() {
    for (kind, dir) in checkpoints() {
        assert!(setpoint::agent::load_agent(dir.path()).is_ok(), "{kind}");
        let mut files: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        files.sort();
        for file in files {
            let seed = std::fs::read(dir.path().join(&file)).unwrap();
            fuzz(&format!("{kind}/{file}"), seed, |bytes| {
                let copy = tempfile::tempdir().unwrap();
                copy_dir(dir.path(), copy.path());
                std::fs::write(copy.path().join(&file), bytes).unwrap();
                setpoint::agent::load_agent(copy.path()).is_ok()
            });
        }
    }
}
