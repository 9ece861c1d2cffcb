//! The fixed-rule baseline: the same set-point in every slot (24 °C / 60 % by default), what a
//! building without a learning controller does.

use super::{Agent, AgentError, Transition};
use std::path::Path;

/// A constant action.
#[derive(Debug, Clone, PartialEq)]
pub struct FixedRule {
    action: Vec<f32>,
}

impl FixedRule {
    /// A rule that always returns `action`.
    pub fn new(action: Vec<f32>) -> Self {
        Self { action }
    }

    /// The paper's building default, 24 °C and 60 % relative humidity.
    pub fn building_default() -> Self {
        Self::new(vec![24.0, 60.0])
    }
}

impl Agent for FixedRule {
    fn name(&self) -> &'static str {
        "fixed"
    }

    fn act(&mut self, _observation: &[f32], _explore: bool) -> Vec<f32> {
        self.action.clone()
    }

    fn observe(&mut self, _transition: Transition<'_>) {}

    fn train(&mut self) {}

    fn end_episode(&mut self) {}

    fn episodes_done(&self) -> usize {
        0
    }

    fn exploration(&self) -> f64 {
        0.0
    }

    fn save(&self, dir: &Path) -> Result<(), AgentError> {
        super::write_checkpoint_json(
            dir,
            &serde_json::json!({ "agent": "fixed", "action": self.action }),
        )
    }

    fn load(&mut self, dir: &Path) -> Result<(), AgentError> {
        #[derive(serde::Deserialize)]
        struct Header {
            agent: String,
            action: Vec<f32>,
        }
        let header: Header = super::read_checkpoint_json(dir)?;
        super::expect_kind(dir, &header.agent, "fixed")?;
        self.action = header.action;
        Ok(())
    }
}
