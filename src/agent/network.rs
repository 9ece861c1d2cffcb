//! What the networks trained in libtorch share with their frozen copies for serving: the
//! hidden-layer non-linearity and the names of the layers in a var store. The learners build their
//! networks with these names and the frozen copies read the weights back by them, so both sides
//! take the layout from here and neither depends on the other.
//!
//! Layout of a multilayer perceptron: hidden linear layers `fc0`, `fc1`, …, each optionally
//! followed by a batch normalization `bn0`, `bn1`, …, then the output layer `out`.

/// Hidden-layer non-linearity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    /// tanh (the paper's choice).
    Tanh,
    /// ReLU (the usual choice for Pendulum baselines).
    Relu,
}

/// Name of the `k`-th (zero-based) hidden linear layer.
pub fn hidden_layer(k: usize) -> String {
    format!("fc{k}")
}

/// Name of the batch normalization after the `k`-th hidden linear layer.
pub fn batch_norm(k: usize) -> String {
    format!("bn{k}")
}

/// Name of the output layer.
pub const OUTPUT_LAYER: &str = "out";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layer_names_follow_the_layout() {
        assert_eq!(hidden_layer(0), "fc0");
        assert_eq!(hidden_layer(12), "fc12");
        assert_eq!(batch_norm(1), "bn1");
        assert_eq!(OUTPUT_LAYER, "out");
    }

    #[test]
    fn activation_names_in_json_are_snake_case() {
        assert_eq!(serde_json::to_string(&Activation::Tanh).unwrap(), "\"tanh\"");
        assert_eq!(
            serde_json::from_str::<Activation>("\"relu\"").unwrap(),
            Activation::Relu
        );
    }
}
