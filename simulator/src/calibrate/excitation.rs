//! The excitation of a calibration: a seeded random sequence of set-point pairs and HVAC-off
//! spells.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::env::SetPoint;

/// Share of the excitation's spells that last 6 to 24 hours: long enough for the slow mode of the
/// mass to settle, so that the fit sees steady operation as well as the fast response.
const LONG_SPELL_SHARE: f64 = 0.25;

/// The excitation: a command per slot, seeded. Each spell lasts 2 to 8 slots, or one in four 12
/// to 48 slots ([`LONG_SPELL_SHARE`]); one spell in eight
/// has the HVAC off, the others draw a cooling set-point in 21–29 °C (0.5 K steps) and a
/// humidity set-point in 50–70 % (5 % steps).
pub fn excitation(seed: u64, slots: u64) -> Vec<Option<SetPoint>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(slots as usize);
    while (out.len() as u64) < slots {
        let hold = if rng.random_bool(LONG_SPELL_SHARE) {
            rng.random_range(12..=48)
        } else {
            rng.random_range(2..=8)
        };
        let command = if rng.random_bool(0.125) {
            None
        } else {
            Some(SetPoint {
                t_set_c: 21.0 + 0.5 * f64::from(rng.random_range(0..=16u32)),
                rh_set_pct: 50.0 + 5.0 * f64::from(rng.random_range(0..=4u32)),
            })
        };
        for _ in 0..hold {
            out.push(command);
        }
    }
    out.truncate(slots as usize);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_excitation_is_seeded_in_bounds_and_holds_its_spells() {
        let a = excitation(3, 2000);
        assert_eq!(a, excitation(3, 2000));
        assert_ne!(a, excitation(4, 2000));
        assert_eq!(a.len(), 2000);
        let off = a.iter().filter(|c| c.is_none()).count();
        assert!(off > 100 && off < 500, "{off} off slots");
        for sp in a.iter().flatten() {
            assert!((21.0..=29.0).contains(&sp.t_set_c) && (50.0..=70.0).contains(&sp.rh_set_pct));
        }
        // Runs of one command: spells of 1 to 4 hours and, one in four, of 6 to 24 hours (two
        // spells in a row may draw the same command and merge).
        let mut runs = vec![1usize];
        for w in a.windows(2) {
            if w[0] == w[1] {
                *runs.last_mut().unwrap() += 1;
            } else {
                runs.push(1);
            }
        }
        assert!(runs[..runs.len() - 1].iter().all(|&r| r >= 2), "{runs:?}");
        let long = runs.iter().filter(|&&r| r >= 12).count();
        assert!(
            long > runs.len() / 8 && long < runs.len() / 2,
            "{long} of {} runs",
            runs.len()
        );
        assert!(
            runs.len() > 2000 / 20 && runs.len() < 2000 / 6,
            "{} runs",
            runs.len()
        );
    }
}
