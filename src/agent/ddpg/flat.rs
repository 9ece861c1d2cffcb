//! Flat weight vectors: a network's trainable weights laid end to end in one tensor
//! ([`FlatWeights`]), and Adam on such a vector ([`FlatAdam`]), which follows `torch.optim.Adam`
//! step for step.

use tch::{Device, Kind, Tensor};

/// A network's trainable weights laid end to end in one tensor: each variable of the var store
/// aliases a slice of it, so Adam and the soft update are a few whole-vector operations instead of
/// a few per weight tensor (the updates of these small networks are bound by operator count).
pub(super) struct FlatWeights {
    /// Every trainable weight, end to end.
    pub(super) flat: Tensor,
    /// The variables, in the order of `flat`.
    pub(super) variables: Vec<Tensor>,
}

impl FlatWeights {
    /// Moves `variables` into one new tensor and points each at its slice.
    pub(super) fn new(mut variables: Vec<Tensor>, device: Device) -> Self {
        let total: i64 = variables.iter().map(|v| v.numel() as i64).sum();
        let flat = Tensor::zeros([total], (Kind::Float, device));
        tch::no_grad(|| {
            let mut offset = 0;
            for variable in &mut variables {
                let n = variable.numel() as i64;
                let mut slot = flat.narrow(0, offset, n).view(variable.size().as_slice());
                slot.copy_(variable);
                variable.set_data(&slot);
                offset += n;
            }
        });
        Self { flat, variables }
    }

    /// The gradient of `loss` with respect to every weight, end to end. Only these weights are
    /// differentiated: the other networks the loss passes through get no weight gradients.
    pub(super) fn gradient(&self, loss: &Tensor) -> Tensor {
        let grads = Tensor::run_backward(&[loss], &self.variables, false, false);
        let flat: Vec<Tensor> = grads.iter().map(|g| g.view([-1])).collect();
        Tensor::cat(&flat, 0)
    }
}

/// Adam (Kingma & Ba 2015) on a flat weight vector, with PyTorch's defaults (β₁ 0.9, β₂ 0.999,
/// ε 1e-8, no weight decay) and its update rule, so it follows `torch.optim.Adam` step for step.
pub(super) struct FlatAdam {
    lr: f64,
    exp_avg: Tensor,
    pub(super) exp_avg_sq: Tensor,
    pub(super) steps: i64,
}

impl FlatAdam {
    const BETA1: f64 = 0.9;
    const BETA2: f64 = 0.999;
    const EPS: f64 = 1e-8;

    pub(super) fn new(lr: f64, weights: &Tensor) -> Self {
        Self {
            lr,
            exp_avg: weights.zeros_like(),
            exp_avg_sq: weights.zeros_like(),
            steps: 0,
        }
    }

    /// One step of `weights` along `grad`.
    pub(super) fn step(&mut self, weights: &mut Tensor, grad: &Tensor) {
        self.steps += 1;
        let t = self.steps as i32;
        let bias1 = 1.0 - Self::BETA1.powi(t);
        let bias2 = 1.0 - Self::BETA2.powi(t);
        let step_size = self.lr / bias1;
        tch::no_grad(|| {
            let _ = self.exp_avg.lerp_(grad, 1.0 - Self::BETA1);
            let _ = self.exp_avg_sq.lerp_(&(grad * grad), 1.0 - Self::BETA2);
            // weights −= step_size · m / (√v / √bias2 + ε), as one addcdiv with the sign and step
            // size folded into the denominator.
            let mut denom = self.exp_avg_sq.sqrt();
            let _ = denom.g_div_scalar_(bias2.sqrt());
            let _ = denom.g_add_scalar_(Self::EPS);
            let _ = denom.g_mul_scalar_(-1.0 / step_size);
            let _ = weights.addcdiv_(&self.exp_avg, &denom);
        });
    }

    /// The moments and step count, for a checkpoint.
    pub(super) fn state(&self) -> [(&'static str, Tensor); 3] {
        [
            ("exp_avg", self.exp_avg.shallow_clone()),
            ("exp_avg_sq", self.exp_avg_sq.shallow_clone()),
            ("steps", Tensor::from_slice(&[self.steps])),
        ]
    }

    /// Restores [`FlatAdam::state`]; `Err` names what does not fit.
    pub(super) fn restore(&mut self, tensors: &[(String, Tensor)]) -> Result<(), String> {
        let get = |name: &str| {
            tensors
                .iter()
                .find(|(n, _)| n == name)
                .map(|(_, t)| t)
                .ok_or_else(|| format!("no tensor {name}"))
        };
        let (m, v, steps) = (get("exp_avg")?, get("exp_avg_sq")?, get("steps")?);
        if m.size() != self.exp_avg.size() || v.size() != self.exp_avg_sq.size() {
            return Err(format!(
                "optimizer moments of {:?} values, the network has {:?}",
                m.size(),
                self.exp_avg.size()
            ));
        }
        tch::no_grad(|| {
            self.exp_avg.copy_(m);
            self.exp_avg_sq.copy_(v);
        });
        self.steps = steps.int64_value(&[0]);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::concatenated;
    use super::*;
    use tch::nn::{self, OptimizerConfig};

    #[test]
    fn flat_adam_follows_libtorch_adam() {
        let x = Tensor::from_slice(&[0.5f32, -1.0, 2.0, 0.25, 1.5, -0.75]).view([2, 3]);
        let make = || {
            let vs = nn::VarStore::new(Device::Cpu);
            let w = vs.root().var_copy(
                "w",
                &Tensor::from_slice(&[0.1f32, -0.2, 0.3, 0.4, -0.5, 0.6]).view([3, 2]),
            );
            let b = vs.root().var_copy("b", &Tensor::from_slice(&[0.05f32, -0.05]));
            (vs, w, b)
        };
        let loss = |w: &Tensor, b: &Tensor| (x.matmul(w) + b).pow_tensor_scalar(2).sum(Kind::Float);
        let (reference_vs, w1, b1) = make();
        let mut reference = nn::Adam::default().build(&reference_vs, 1e-2).unwrap();
        let (_vs, w2, b2) = make();
        let mut weights = FlatWeights::new(vec![w2.shallow_clone(), b2.shallow_clone()], Device::Cpu);
        let mut adam = FlatAdam::new(1e-2, &weights.flat);
        for _ in 0..50 {
            reference.backward_step(&loss(&w1, &b1));
            let grad = weights.gradient(&loss(&w2, &b2));
            adam.step(&mut weights.flat, &grad);
        }
        let diff = |a: &Tensor, b: &Tensor| (a - b).abs().max().double_value(&[]);
        assert!(diff(&w1, &w2) < 1e-6, "w: {}", diff(&w1, &w2));
        assert!(diff(&b1, &b2) < 1e-6, "b: {}", diff(&b1, &b2));
        // The variables are views of the flat tensor, so they moved with it.
        assert!(diff(&concatenated(&weights), &weights.flat) == 0.0);
    }
}
