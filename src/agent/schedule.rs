//! Linear schedules over episodes: a value that falls (or rises) in equal steps from `start` at
//! the first episode to `end` at episode `episodes`, and stays at `end` afterwards. The ε of DQN
//! and of the tabular learners and the scale σ of DDPG's exploration noise each follow one.
//!
//! The configurations keep their own field names (`epsilon_start`, `sigma_start`, …) in their saved
//! JSON and build the schedule from them.

/// A value interpolated linearly over the first `episodes` episodes.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LinearSchedule {
    /// Value at the first episode (episode 0).
    pub start: f64,
    /// Value reached at episode `episodes` and kept afterwards.
    pub end: f64,
    /// Episodes over which the value moves from `start` to `end`; 0 means `end` from the start.
    pub episodes: usize,
}

impl LinearSchedule {
    /// From `start` to `end` over `episodes` episodes.
    pub const fn new(start: f64, end: f64, episodes: usize) -> Self {
        Self { start, end, episodes }
    }

    /// The value at a given (zero-based) episode: `start + (end − start)·episode/episodes` before
    /// `episodes`, `end` from then on.
    pub fn at(&self, episode: usize) -> f64 {
        if self.episodes == 0 || episode >= self.episodes {
            return self.end;
        }
        let frac = episode as f64 / self.episodes as f64;
        self.start + (self.end - self.start) * frac
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The interpolation as DQN, the tabular learners and the noise schedule each wrote it.
    fn reference(start: f64, end: f64, episodes: usize, episode: usize) -> f64 {
        if episodes == 0 || episode >= episodes {
            return end;
        }
        let f = episode as f64 / episodes as f64;
        start + (end - start) * f
    }

    #[test]
    fn matches_the_per_agent_formula_bit_for_bit() {
        let cases = [
            (0.7, 0.1, 300),
            (1.0, 0.05, 300),
            (0.1, 0.1, 0),
            (0.9, 0.1, 13),
            (0.05, 1.0, 7),
            (0.3, 0.3, 40),
            (1.0, 0.0, 1),
            (0.123_456_789, 0.987_654_321, 997),
        ];
        for (start, end, episodes) in cases {
            let schedule = LinearSchedule { start, end, episodes };
            for episode in 0..episodes + 50 {
                assert_eq!(
                    schedule.at(episode).to_bits(),
                    reference(start, end, episodes, episode).to_bits(),
                    "{schedule:?} at episode {episode}"
                );
            }
            assert_eq!(schedule.at(usize::MAX), end);
        }
    }

    #[test]
    fn is_linear_then_flat() {
        let schedule = LinearSchedule {
            start: 0.7,
            end: 0.1,
            episodes: 300,
        };
        assert_eq!(schedule.at(0), 0.7);
        assert!((schedule.at(150) - 0.4).abs() < 1e-12);
        assert_eq!(schedule.at(300), 0.1);
        assert_eq!(schedule.at(1000), 0.1);
    }
}
