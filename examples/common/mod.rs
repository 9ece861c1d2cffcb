//! What the comfort harnesses share: their first four arguments, `DATA random|building SEED K`.

use setpoint::comfort::dataset::{load, Dataset, SplitKind};

/// The command line's arguments, the data set of the first, the split kind of the second, the
/// seed of the third and the count (committee members or folds) of the fourth.
pub fn leading_args() -> (Vec<String>, Dataset, SplitKind, u64, usize) {
    let args: Vec<String> = std::env::args().collect();
    let dataset = load(std::path::Path::new(&args[1])).expect("DATA: a readable measurement table");
    let kind = match args[2].as_str() {
        "building" => SplitKind::Building,
        "random" => SplitKind::Random,
        other => panic!("the split is random or building, not {other:?}"),
    };
    let seed: u64 = args[3].parse().expect("SEED");
    let k: usize = args[4].parse().expect("K");
    (args, dataset, kind, seed, k)
}
