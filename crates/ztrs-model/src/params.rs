//! The trainable tensors of a model, initialised from a seeded generator (so a seed gives the same
//! weights on every machine), as candle `Var`s by name.

use crate::error::{Error, Result};
use candle_core::{Device, Tensor, Var};
use candle_nn::{Conv2d, Conv2dConfig, Linear};
use std::collections::BTreeMap;
use ztrs_vocab::rng::SplitMix64;

/// Where the values of the tensors come from.
#[derive(Debug)]
pub(crate) enum Source {
    /// Drawn from a seeded generator.
    Seed(SplitMix64),
    /// Loaded (a checkpoint), by name; each is taken once.
    Loaded(BTreeMap<String, Tensor>),
}

/// The named tensors of a model: trainable `Var`s, or constants (inference: no autograd graph).
#[derive(Debug)]
pub(crate) struct ParamStore {
    vars: BTreeMap<String, Var>,
    tensors: BTreeMap<String, Tensor>,
    source: Source,
    trainable: bool,
    device: Device,
}

impl ParamStore {
    /// Trainable tensors drawn from `seed`.
    pub(crate) fn new(seed: u64, device: &Device) -> Self {
        ParamStore {
            vars: BTreeMap::new(),
            tensors: BTreeMap::new(),
            source: Source::Seed(SplitMix64::new(seed)),
            trainable: true,
            device: device.clone(),
        }
    }

    /// Tensors taken from `loaded` (by name, each of the shape the model asks for), trainable or
    /// constant.
    pub(crate) fn from_loaded(
        loaded: BTreeMap<String, Tensor>,
        trainable: bool,
        device: &Device,
    ) -> Self {
        ParamStore {
            vars: BTreeMap::new(),
            tensors: BTreeMap::new(),
            source: Source::Loaded(loaded),
            trainable,
            device: device.clone(),
        }
    }

    /// The tensor `name` of `shape`: drawn from `init` or taken from the loaded ones.
    fn var(&mut self, name: &str, shape: &[usize], init: Init) -> Result<Tensor> {
        let tensor = match &mut self.source {
            Source::Seed(rng) => {
                Tensor::from_vec(draw(rng, shape.iter().product(), init), shape, &self.device)?
            }
            Source::Loaded(loaded) => {
                let Some(t) = loaded.remove(name) else {
                    return Err(Error::Checkpoint {
                        path: "checkpoint".into(),
                        reason: format!("tensor {name} {shape:?} is missing"),
                    });
                };
                if t.dims() != shape {
                    return Err(Error::Checkpoint {
                        path: "checkpoint".into(),
                        reason: format!(
                            "tensor {name}: the checkpoint has shape {:?}, the config wants {shape:?}",
                            t.dims()
                        ),
                    });
                }
                t.to_device(&self.device)?
            }
        };
        let tensor = if self.trainable {
            let var = Var::from_tensor(&tensor)?;
            let t = var.as_tensor().clone();
            let _ = self.vars.insert(name.to_string(), var);
            t
        } else {
            tensor
        };
        let _ = self.tensors.insert(name.to_string(), tensor.clone());
        Ok(tensor)
    }

    /// A linear layer `inputs → outputs` initialised as PyTorch's (weight and bias uniform in
    /// ±1/sqrt(inputs)).
    pub(crate) fn linear(
        &mut self,
        name: &str,
        inputs: usize,
        outputs: usize,
        bias: bool,
    ) -> Result<Linear> {
        let bound = 1.0 / (inputs as f64).sqrt();
        let w = self.var(
            &format!("{name}.weight"),
            &[outputs, inputs],
            Init::Uniform(bound),
        )?;
        let b = if bias {
            Some(self.var(&format!("{name}.bias"), &[outputs], Init::Uniform(bound))?)
        } else {
            None
        };
        Ok(Linear::new(w, b))
    }

    /// A `k × k` convolution with bias, initialised as PyTorch's (±1/sqrt(fan in)).
    pub(crate) fn conv(
        &mut self,
        name: &str,
        inputs: usize,
        outputs: usize,
        k: usize,
        stride: usize,
        padding: usize,
    ) -> Result<Conv2d> {
        let bound = 1.0 / ((inputs * k * k) as f64).sqrt();
        let w = self.var(
            &format!("{name}.weight"),
            &[outputs, inputs, k, k],
            Init::Uniform(bound),
        )?;
        let b = self.var(&format!("{name}.bias"), &[outputs], Init::Uniform(bound))?;
        Ok(Conv2d::new(
            w,
            Some(b),
            Conv2dConfig {
                padding,
                stride,
                ..Default::default()
            },
        ))
    }

    /// A layer norm's weight (ones) and bias (zeros).
    pub(crate) fn layer_norm(&mut self, name: &str, width: usize) -> Result<(Tensor, Tensor)> {
        Ok((
            self.var(&format!("{name}.weight"), &[width], Init::Constant(1.0))?,
            self.var(&format!("{name}.bias"), &[width], Init::Constant(0.0))?,
        ))
    }

    /// An embedding table `rows × width`, normal(0, 1) as PyTorch's.
    pub(crate) fn embedding(&mut self, name: &str, rows: usize, width: usize) -> Result<Tensor> {
        self.var(&format!("{name}.weight"), &[rows, width], Init::Normal(1.0))
    }

    /// A tensor of `shape`, uniform in ±`bound`.
    pub(crate) fn uniform(&mut self, name: &str, shape: &[usize], bound: f64) -> Result<Tensor> {
        self.var(name, shape, Init::Uniform(bound))
    }

    /// The trainable variables (empty for constants) and every tensor, by name; loaded tensors the
    /// model did not ask for are an error.
    pub(crate) fn finish(self) -> Result<(BTreeMap<String, Var>, BTreeMap<String, Tensor>)> {
        if let Source::Loaded(left) = &self.source
            && let Some(name) = left.keys().next()
        {
            return Err(Error::Checkpoint {
                path: "checkpoint".into(),
                reason: format!("tensor {name} is not part of this model's config"),
            });
        }
        Ok((self.vars, self.tensors))
    }
}

#[derive(Clone, Copy, Debug)]
enum Init {
    Uniform(f64),
    Normal(f64),
    Constant(f64),
}

fn draw(rng: &mut SplitMix64, n: usize, init: Init) -> Vec<f32> {
    match init {
        Init::Uniform(bound) => (0..n)
            .map(|_| ((2.0 * rng.next_f64() - 1.0) * bound) as f32)
            .collect(),
        Init::Normal(std) => (0..n)
            .map(|_| {
                // Box-Muller.
                let u1 = rng.next_f64().max(1e-300);
                let u2 = rng.next_f64();
                ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos() * std) as f32
            })
            .collect(),
        Init::Constant(v) => vec![v as f32; n],
    }
}
