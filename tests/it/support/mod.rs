//! Shared helpers of the integration tests: the comfort model of the building problem in tests,
//! which is the library's ISO 7730 PMV ([`setpoint::comfort::pmv::Pmv`]).

use setpoint::comfort::ComfortModel;
use std::sync::Arc;

/// Fanger's PMV (ISO 7730:2005), computed outside the standard's ranges too.
pub use setpoint::comfort::pmv::Pmv as TestPmv;

/// The test comfort model, shared.
pub fn comfort() -> Arc<dyn ComfortModel> {
    Arc::new(TestPmv)
}
