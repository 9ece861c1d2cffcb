//! The per-zone memory of the HTTP API's per-slot change limit: the last set-points answered for
//! each zone a caller named, bounded to a configured number of zones with the least recently
//! answered one forgotten first. The bridge loop keeps its own memory of the database's zones, so
//! no HTTP request can move the baseline of a zone the bridge controls.

use std::collections::{HashMap, VecDeque};

use crate::sim::SetPoint;

/// The last set-points per zone, at most `capacity` zones.
#[derive(Debug)]
pub struct RecentSetpoints {
    capacity: usize,
    /// Each zone's last set-points and the tick of that answer.
    entries: HashMap<String, (SetPoint, u64)>,
    /// Answers oldest first; an entry whose tick is no longer its zone's is stale and skipped.
    order: VecDeque<(String, u64)>,
    tick: u64,
}

impl RecentSetpoints {
    /// An empty memory of at most `capacity` zones (at least one).
    pub fn new(capacity: usize) -> Self {
        Self {
            capacity: capacity.max(1),
            entries: HashMap::new(),
            order: VecDeque::new(),
            tick: 0,
        }
    }

    /// The last set-points answered for `zone`.
    pub fn get(&self, zone: &str) -> Option<SetPoint> {
        self.entries.get(zone).map(|(sp, _)| *sp)
    }

    /// Records the answer for `zone`, forgetting the least recently answered zones beyond the
    /// capacity.
    pub fn insert(&mut self, zone: &str, sp: SetPoint) {
        self.tick += 1;
        self.entries.insert(zone.to_owned(), (sp, self.tick));
        self.order.push_back((zone.to_owned(), self.tick));
        while self.entries.len() > self.capacity {
            let Some((oldest, tick)) = self.order.pop_front() else {
                break;
            };
            if self.entries.get(&oldest).is_some_and(|(_, t)| *t == tick) {
                self.entries.remove(&oldest);
            }
        }
        // Zones answered again leave stale entries behind; drop them before they outnumber the
        // live ones, so that the queue stays within twice the capacity.
        if self.order.len() > 2 * self.capacity + 16 {
            let entries = &self.entries;
            self.order
                .retain(|(zone, tick)| entries.get(zone).is_some_and(|(_, t)| t == tick));
        }
    }

    /// Zones remembered.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether no zone is remembered.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Entries in the order queue (live and stale), for the bound's tests.
    pub fn queued(&self) -> usize {
        self.order.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sp(t: f64) -> SetPoint {
        SetPoint {
            t_set_c: t,
            rh_set_pct: 60.0,
        }
    }

    #[test]
    fn the_least_recently_answered_zone_is_forgotten_first() {
        let mut memory = RecentSetpoints::new(2);
        memory.insert("a", sp(20.0));
        memory.insert("b", sp(21.0));
        memory.insert("a", sp(22.0));
        memory.insert("c", sp(23.0));
        assert_eq!(memory.len(), 2);
        assert_eq!(memory.get("b"), None);
        assert_eq!(memory.get("a"), Some(sp(22.0)));
        assert_eq!(memory.get("c"), Some(sp(23.0)));
    }

    #[test]
    fn a_flood_of_names_or_of_repeats_stays_within_the_bound() {
        let mut memory = RecentSetpoints::new(100);
        for i in 0..100_000 {
            memory.insert(&format!("zone-{i}"), sp(24.0));
            assert!(memory.len() <= 100 && memory.queued() <= 216);
        }
        for _ in 0..10_000 {
            memory.insert("same", sp(24.0));
        }
        assert!(
            memory.len() <= 100 && memory.queued() <= 216,
            "{}",
            memory.queued()
        );
        assert_eq!(memory.get("same"), Some(sp(24.0)));
    }
}
