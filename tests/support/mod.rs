//! Shared helpers of the integration tests: a compact ISO 7730 PMV used as the comfort model of
//! the building problem in tests (the library's comfort models live in the comfort module).

use setpoint::comfort::{ComfortInputs, ComfortModel};
use std::sync::Arc;

/// Fanger's PMV (ISO 7730:2005 annex D), without range checks.
#[derive(Debug, Clone, Copy)]
pub struct TestPmv;

impl ComfortModel for TestPmv {
    fn name(&self) -> &str {
        "test_pmv"
    }

    fn sensation(&self, i: &ComfortInputs) -> f64 {
        let (ta, tr, vel, rh, met, clo) = (i.ta_c, i.tr_c, i.vel_m_s, i.rh_pct, i.met, i.clo);
        let pa = rh * 10.0 * (16.6536 - 4030.183 / (ta + 235.0)).exp();
        let icl = 0.155 * clo;
        let m = met * 58.15;
        let mw = m;
        let fcl = if icl <= 0.078 {
            1.0 + 1.29 * icl
        } else {
            1.05 + 0.645 * icl
        };
        let hcf = 12.1 * vel.sqrt();
        let taa = ta + 273.0;
        let tra = tr + 273.0;
        let tcla = taa + (35.5 - ta) / (3.5 * icl + 0.1);
        let p1 = icl * fcl;
        let p2 = p1 * 3.96;
        let p3 = p1 * 100.0;
        let p4 = p1 * taa;
        let p5 = 308.7 - 0.028 * mw + p2 * (tra / 100.0).powi(4);
        let mut xn = tcla / 100.0;
        let mut xf = tcla / 50.0;
        let mut hc = hcf;
        for _ in 0..150 {
            if (xn - xf).abs() <= 0.00015 {
                break;
            }
            xf = (xf + xn) / 2.0;
            let hcn = 2.38 * (100.0 * xf - taa).abs().powf(0.25);
            hc = hcf.max(hcn);
            xn = (p5 + p4 * hc - p2 * xf.powi(4)) / (100.0 + p3 * hc);
        }
        let tcl = 100.0 * xn - 273.0;
        let hl1 = 3.05e-3 * (5733.0 - 6.99 * mw - pa);
        let hl2 = if mw > 58.15 { 0.42 * (mw - 58.15) } else { 0.0 };
        let hl3 = 1.7e-5 * m * (5867.0 - pa);
        let hl4 = 0.0014 * m * (34.0 - ta);
        let hl5 = 3.96 * fcl * (xn.powi(4) - (tra / 100.0).powi(4));
        let hl6 = fcl * hc * (tcl - ta);
        let ts = 0.303 * (-0.036 * m).exp() + 0.028;
        ts * (mw - hl1 - hl2 - hl3 - hl4 - hl5 - hl6)
    }
}

/// The test comfort model, shared.
pub fn comfort() -> Arc<dyn ComfortModel> {
    Arc::new(TestPmv)
}
