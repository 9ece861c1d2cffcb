//! Experience replay (Lin 1992; as used by Mnih et al. 2015 and Lillicrap et al. 2015): a ring
//! buffer of transitions sampled uniformly in mini-batches, stored as flat `f32` arrays so a batch
//! is a few copies into contiguous memory, ready to become tensors.

use super::{AgentError, MAX_REPLAY_CAPACITY};
use rand::Rng;
use std::io::{Read, Write};
use std::path::Path;

/// A uniformly sampled mini-batch, row-major.
#[derive(Debug, Clone, Default)]
pub struct Batch {
    /// Rows of the batch.
    pub len: usize,
    /// Observations, `len × obs_dim`.
    pub observations: Vec<f32>,
    /// Actions, `len × action_dim`.
    pub actions: Vec<f32>,
    /// Rewards, `len`.
    pub rewards: Vec<f32>,
    /// Next observations, `len × obs_dim`.
    pub next_observations: Vec<f32>,
    /// 1.0 where the transition ended in a terminal state, else 0.0, `len`.
    pub terminals: Vec<f32>,
}

impl Batch {
    /// Empties the batch, keeping its allocations.
    pub fn clear(&mut self) {
        self.len = 0;
        self.observations.clear();
        self.actions.clear();
        self.rewards.clear();
        self.next_observations.clear();
        self.terminals.clear();
    }
}

/// A fixed-capacity ring buffer of (s, a, r, s′, terminal) transitions.
#[derive(Debug, Clone)]
pub struct ReplayBuffer {
    capacity: usize,
    obs_dim: usize,
    action_dim: usize,
    len: usize,
    next: usize,
    observations: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    next_observations: Vec<f32>,
    terminals: Vec<f32>,
}

const MAGIC: &[u8; 8] = b"SPREPLY1";

impl ReplayBuffer {
    /// An empty buffer holding up to `capacity` transitions.
    pub fn new(capacity: usize, obs_dim: usize, action_dim: usize) -> Self {
        let capacity = capacity.max(1);
        Self {
            capacity,
            obs_dim,
            action_dim,
            len: 0,
            next: 0,
            observations: vec![0.0; capacity * obs_dim],
            actions: vec![0.0; capacity * action_dim],
            rewards: vec![0.0; capacity],
            next_observations: vec![0.0; capacity * obs_dim],
            terminals: vec![0.0; capacity],
        }
    }

    /// Transitions held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when no transition is held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Maximum transitions held; the oldest is overwritten beyond it.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Drops every transition, keeping the allocation.
    pub fn clear(&mut self) {
        self.len = 0;
        self.next = 0;
    }

    /// Stores one transition, overwriting the oldest when full.
    pub fn push(&mut self, obs: &[f32], action: &[f32], reward: f32, next_obs: &[f32], terminal: bool) {
        let i = self.next;
        let (o, a) = (self.obs_dim, self.action_dim);
        self.observations[i * o..(i + 1) * o].copy_from_slice(obs);
        self.actions[i * a..(i + 1) * a].copy_from_slice(action);
        self.rewards[i] = reward;
        self.next_observations[i * o..(i + 1) * o].copy_from_slice(next_obs);
        self.terminals[i] = if terminal { 1.0 } else { 0.0 };
        self.next = (i + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
    }

    /// Samples `batch_size` transitions uniformly with replacement into `batch`, reusing its
    /// allocations. Panics on an empty buffer.
    pub fn sample_into<R: Rng + ?Sized>(&self, rng: &mut R, batch_size: usize, batch: &mut Batch) {
        batch.clear();
        self.sample_append(rng, batch_size, batch);
    }

    /// Samples `rows` transitions uniformly with replacement and appends them to `batch` (rows
    /// from another buffer, e.g. demonstrations beside experience). Panics on an empty buffer
    /// when `rows` is positive.
    pub fn sample_append<R: Rng + ?Sized>(&self, rng: &mut R, rows: usize, batch: &mut Batch) {
        if rows == 0 {
            return;
        }
        assert!(!self.is_empty(), "sampling from an empty replay buffer");
        let (o, a) = (self.obs_dim, self.action_dim);
        batch.len += rows;
        for _ in 0..rows {
            let i = rng.random_range(0..self.len);
            batch
                .observations
                .extend_from_slice(&self.observations[i * o..(i + 1) * o]);
            batch.actions.extend_from_slice(&self.actions[i * a..(i + 1) * a]);
            batch.rewards.push(self.rewards[i]);
            batch
                .next_observations
                .extend_from_slice(&self.next_observations[i * o..(i + 1) * o]);
            batch.terminals.push(self.terminals[i]);
        }
    }

    /// Writes the buffer to a file (a small header, then little-endian `f32` arrays).
    pub fn save(&self, path: &Path) -> Result<(), AgentError> {
        let io = |source| AgentError::Io {
            path: path.to_path_buf(),
            source,
        };
        let mut out = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
        out.write_all(MAGIC).map_err(io)?;
        for n in [self.capacity, self.obs_dim, self.action_dim, self.len, self.next] {
            out.write_all(&(n as u64).to_le_bytes()).map_err(io)?;
        }
        for array in [
            &self.observations,
            &self.actions,
            &self.rewards,
            &self.next_observations,
            &self.terminals,
        ] {
            for x in array.iter() {
                out.write_all(&x.to_le_bytes()).map_err(io)?;
            }
        }
        out.flush().map_err(io)
    }

    /// Reads a buffer written by [`ReplayBuffer::save`], checking its shape against the agent's.
    pub fn load(path: &Path, obs_dim: usize, action_dim: usize) -> Result<Self, AgentError> {
        let corrupt = |why: &str| AgentError::CorruptCheckpoint {
            path: path.to_path_buf(),
            reason: why.to_string(),
        };
        let io = |source| AgentError::Io {
            path: path.to_path_buf(),
            source,
        };
        let mut file = std::fs::File::open(path).map_err(io)?;
        let file_len = file.metadata().map_err(io)?.len();
        let mut header = [0u8; 48];
        if file_len < 48 || file.read_exact(&mut header).is_err() || &header[..8] != MAGIC {
            return Err(corrupt("not a setpoint replay file"));
        }
        let word = |k: usize| u64::from_le_bytes(header[8 + 8 * k..16 + 8 * k].try_into().unwrap());
        let (capacity, o, a, len, next) = (word(0), word(1), word(2), word(3), word(4));
        if o != obs_dim as u64 || a != action_dim as u64 {
            return Err(corrupt("replay shape differs from the agent's"));
        }
        // The length the header implies is checked against the file before anything is allocated.
        let body = capacity
            .checked_mul(2 * o + a + 2)
            .and_then(|floats| floats.checked_mul(4))
            .filter(|_| capacity <= MAX_REPLAY_CAPACITY as u64)
            .ok_or_else(|| corrupt("implausible capacity"))?;
        if file_len != 48 + body || len > capacity || next >= capacity.max(1) {
            return Err(corrupt("truncated or inconsistent replay file"));
        }
        let (capacity, o, a, len, next) = (
            capacity as usize,
            o as usize,
            a as usize,
            len as usize,
            next as usize,
        );
        let mut bytes = Vec::with_capacity(body as usize);
        file.read_to_end(&mut bytes).map_err(io)?;
        if bytes.len() as u64 != body {
            return Err(corrupt("truncated replay file"));
        }
        let mut values = bytes
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()));
        let mut take = |n: usize| values.by_ref().take(n).collect::<Vec<f32>>();
        Ok(Self {
            capacity,
            obs_dim: o,
            action_dim: a,
            len,
            next,
            observations: take(capacity * o),
            actions: take(capacity * a),
            rewards: take(capacity),
            next_observations: take(capacity * o),
            terminals: take(capacity),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn ring_overwrites_oldest_and_samples_stored_rows() {
        let mut buffer = ReplayBuffer::new(3, 2, 1);
        for k in 0..5 {
            let x = k as f32;
            buffer.push(&[x, x], &[x], x, &[x + 1.0, x + 1.0], k == 4);
        }
        assert_eq!(buffer.len(), 3);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let mut batch = Batch::default();
        buffer.sample_into(&mut rng, 64, &mut batch);
        assert_eq!(batch.observations.len(), 128);
        for r in 0..64 {
            let x = batch.rewards[r];
            assert!((2.0..=4.0).contains(&x), "old rows must be gone");
            assert_eq!(batch.observations[2 * r], x);
            assert_eq!(batch.next_observations[2 * r + 1], x + 1.0);
            assert_eq!(batch.terminals[r], if x == 4.0 { 1.0 } else { 0.0 });
        }
    }

    #[test]
    fn rows_from_a_second_buffer_are_appended_after_the_first() {
        let (mut first, mut second) = (ReplayBuffer::new(4, 1, 1), ReplayBuffer::new(4, 1, 1));
        first.push(&[1.0], &[1.0], 1.0, &[1.0], false);
        second.push(&[2.0], &[2.0], 2.0, &[2.0], true);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let mut batch = Batch::default();
        first.sample_into(&mut rng, 5, &mut batch);
        second.sample_append(&mut rng, 3, &mut batch);
        assert_eq!(batch.len, 8);
        assert_eq!(batch.rewards, [1.0, 1.0, 1.0, 1.0, 1.0, 2.0, 2.0, 2.0]);
        assert_eq!(batch.observations.len(), 8);
        assert_eq!(batch.terminals[7], 1.0);
        // Nothing to append from an empty buffer is no rows, not a panic.
        ReplayBuffer::new(2, 1, 1).sample_append(&mut rng, 0, &mut batch);
        assert_eq!(batch.len, 8);
        first.sample_into(&mut rng, 2, &mut batch);
        assert_eq!((batch.len, batch.rewards.len()), (2, 2));
    }

    #[test]
    fn a_cleared_buffer_samples_only_what_came_after() {
        let mut buffer = ReplayBuffer::new(4, 1, 1);
        for k in 0..6 {
            buffer.push(&[k as f32], &[0.0], k as f32, &[0.0], false);
        }
        buffer.clear();
        assert!(buffer.is_empty());
        buffer.push(&[9.0], &[0.0], 9.0, &[0.0], false);
        assert_eq!(buffer.len(), 1);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut batch = Batch::default();
        buffer.sample_into(&mut rng, 16, &mut batch);
        assert!(batch.rewards.iter().all(|&r| r == 9.0), "{:?}", batch.rewards);
    }

    #[test]
    fn save_load_round_trip_and_corruption_is_reported() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("replay.bin");
        let mut buffer = ReplayBuffer::new(4, 1, 1);
        buffer.push(&[1.0], &[2.0], 3.0, &[4.0], false);
        buffer.save(&path).unwrap();
        let loaded = ReplayBuffer::load(&path, 1, 1).unwrap();
        assert_eq!(loaded.len(), 1);
        assert_eq!(loaded.rewards[0], 3.0);
        std::fs::write(&path, b"garbage").unwrap();
        let error = ReplayBuffer::load(&path, 1, 1).unwrap_err();
        assert!(error.to_string().contains("corrupt"), "{error}");
    }
}
