//! Adam (Kingma and Ba 2015) with decoupled weight decay, whose state can be saved and restored, so
//! that a resumed training run continues bit for bit (candle-nn's `AdamW` keeps its moments private).
//!
//! Per step t (from 1), for each weight θ with gradient g: m ← β₁m + (1 − β₁)g, v ← β₂v + (1 − β₂)g²,
//! θ ← θ(1 − lr·wd) − lr · (m / (1 − β₁ᵗ)) / (√(v / (1 − β₂ᵗ)) + ε), the update of PyTorch's `AdamW`
//! (and candle-nn's). A weight without a gradient in a step keeps its value and its moments.

use crate::error::{Error, Result};
use candle_core::backprop::GradStore;
use candle_core::{Tensor, Var};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The optimiser's settings (the `[optimizer]` table of a training config).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdamConfig {
    /// Learning rate.
    #[serde(default = "default_lr")]
    pub lr: f64,
    /// β₁.
    #[serde(default = "default_beta1")]
    pub beta1: f64,
    /// β₂.
    #[serde(default = "default_beta2")]
    pub beta2: f64,
    /// ε.
    #[serde(default = "default_eps")]
    pub eps: f64,
    /// Decoupled weight decay (0: none, the paper's setting).
    #[serde(default)]
    pub weight_decay: f64,
}

fn default_lr() -> f64 {
    2e-4
}
fn default_beta1() -> f64 {
    0.9
}
fn default_beta2() -> f64 {
    0.999
}
fn default_eps() -> f64 {
    1e-8
}

impl Default for AdamConfig {
    fn default() -> Self {
        AdamConfig {
            lr: default_lr(),
            beta1: default_beta1(),
            beta2: default_beta2(),
            eps: default_eps(),
            weight_decay: 0.0,
        }
    }
}

impl AdamConfig {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`Error::Config`] naming the field.
    pub fn validate(&self) -> Result<()> {
        let check = |field: &str, ok: bool, expected: &str, value: f64| {
            if ok {
                Ok(())
            } else {
                Err(Error::Config {
                    field: format!("optimizer.{field}"),
                    reason: format!("{value}; expected {expected}"),
                })
            }
        };
        check(
            "lr",
            self.lr.is_finite() && self.lr > 0.0,
            "a finite value > 0",
            self.lr,
        )?;
        check(
            "beta1",
            (0.0..1.0).contains(&self.beta1),
            "a value in [0, 1)",
            self.beta1,
        )?;
        check(
            "beta2",
            (0.0..1.0).contains(&self.beta2),
            "a value in [0, 1)",
            self.beta2,
        )?;
        check(
            "eps",
            self.eps.is_finite() && self.eps > 0.0,
            "a finite value > 0",
            self.eps,
        )?;
        check(
            "weight_decay",
            self.weight_decay.is_finite() && self.weight_decay >= 0.0,
            "a finite value >= 0",
            self.weight_decay,
        )
    }
}

/// Adam over a model's named weights.
#[derive(Debug)]
pub struct Adam {
    config: AdamConfig,
    steps: u64,
    /// (m, v) per weight name.
    moments: BTreeMap<String, (Tensor, Tensor)>,
}

impl Adam {
    /// A fresh optimiser (zero moments) for `vars`.
    ///
    /// # Errors
    /// [`Error::Config`]; candle errors.
    pub fn new(config: &AdamConfig, vars: &BTreeMap<String, Var>) -> Result<Self> {
        config.validate()?;
        let moments = vars
            .iter()
            .map(|(name, var)| {
                let zeros = var.as_tensor().zeros_like()?;
                Ok((name.clone(), (zeros.clone(), zeros)))
            })
            .collect::<Result<_>>()?;
        Ok(Adam {
            config: config.clone(),
            steps: 0,
            moments,
        })
    }

    /// The settings.
    pub fn config(&self) -> &AdamConfig {
        &self.config
    }

    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// One update of `vars` from `grads` (module doc).
    ///
    /// # Errors
    /// [`Error::Input`] for a weight the optimiser does not know; candle errors.
    pub fn step(&mut self, vars: &BTreeMap<String, Var>, grads: &GradStore) -> Result<()> {
        self.steps += 1;
        let c = &self.config;
        let t = self.steps as i32;
        let bias1 = 1.0 - c.beta1.powi(t);
        let bias2 = 1.0 - c.beta2.powi(t);
        for (name, var) in vars {
            let Some(g) = grads.get(var.as_tensor()) else {
                continue;
            };
            let (m, v) = self.moments.get_mut(name).ok_or_else(|| Error::Input {
                what: "optimizer".into(),
                reason: format!("weight {name} has no moments"),
            })?;
            let new_m = (m.affine(c.beta1, 0.0)? + g.affine(1.0 - c.beta1, 0.0)?)?;
            let new_v = (v.affine(c.beta2, 0.0)? + g.sqr()?.affine(1.0 - c.beta2, 0.0)?)?;
            let denominator = (new_v.affine(1.0 / bias2, 0.0)?.sqrt()? + c.eps)?;
            let update = (new_m.affine(1.0 / bias1, 0.0)? / denominator)?;
            let theta = var.as_tensor();
            let decayed = if c.weight_decay > 0.0 {
                theta.affine(1.0 - c.lr * c.weight_decay, 0.0)?
            } else {
                theta.clone()
            };
            var.set(&(decayed - update.affine(c.lr, 0.0)?)?)?;
            *m = new_m;
            *v = new_v;
        }
        Ok(())
    }

    /// The state as named tensors (`m.<weight>`, `v.<weight>`) and the step count.
    pub fn state(&self) -> (Vec<(String, Tensor)>, u64) {
        let mut tensors = Vec::with_capacity(2 * self.moments.len());
        for (name, (m, v)) in &self.moments {
            tensors.push((format!("m.{name}"), m.clone()));
            tensors.push((format!("v.{name}"), v.clone()));
        }
        (tensors, self.steps)
    }

    /// An optimiser for `vars` continuing from a saved [`Adam::state`].
    ///
    /// # Errors
    /// [`Error::Input`] when a weight's moment is missing or of another shape; [`Error::Config`].
    pub fn from_state(
        config: &AdamConfig,
        vars: &BTreeMap<String, Var>,
        tensors: &BTreeMap<String, Tensor>,
        steps: u64,
    ) -> Result<Self> {
        config.validate()?;
        let mut moments = BTreeMap::new();
        for (name, var) in vars {
            let get = |kind: &str| {
                let key = format!("{kind}.{name}");
                let t = tensors.get(&key).ok_or_else(|| Error::Input {
                    what: "optimizer state".into(),
                    reason: format!("{key} is missing"),
                })?;
                if t.dims() != var.as_tensor().dims() {
                    return Err(Error::Input {
                        what: "optimizer state".into(),
                        reason: format!(
                            "{key} is {:?}, the weight {:?}",
                            t.dims(),
                            var.as_tensor().dims()
                        ),
                    });
                }
                Ok(t.clone())
            };
            moments.insert(name.clone(), (get("m")?, get("v")?));
        }
        if tensors.len() != 2 * vars.len() {
            return Err(Error::Input {
                what: "optimizer state".into(),
                reason: format!(
                    "{} moments for {} weights (another model?)",
                    tensors.len(),
                    vars.len()
                ),
            });
        }
        Ok(Adam {
            config: config.clone(),
            steps,
            moments,
        })
    }
}

/// √(Σ g²) over every weight's gradient (the weights without one count 0).
///
/// # Errors
/// candle errors.
pub fn grad_norm(vars: &BTreeMap<String, Var>, grads: &GradStore) -> Result<f64> {
    let mut total = 0.0f64;
    for var in vars.values() {
        if let Some(g) = grads.get(var.as_tensor()) {
            total += f64::from(g.sqr()?.sum_all()?.to_scalar::<f32>()?);
        }
    }
    Ok(total.sqrt())
}
