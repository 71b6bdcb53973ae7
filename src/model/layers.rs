//! The two building blocks every other module uses: [`Linear`] and [`RmsNorm`].
//!
//! Every matrix product of the model goes through [`Linear`], so a faster backend (pre-packed weights, oneDNN
//! bf16 on AMX) can be plugged in at this one seam without touching model code.

use crate::backend::onednn::PackedLinear;
use crate::backend::Backend;
use candle_core::{DType, Module, Result, Tensor, D};
use candle_nn::VarBuilder;
use std::sync::Arc;

/// What follows the product inside the same kernel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Epilogue {
    None,
    /// Exact (erf) GELU, as `nn.GELU()` (the vision merger, spec §3.6).
    GeluErf,
}

#[derive(Debug, Clone)]
enum Kernel {
    /// candle's gemm on the weight as stored (`[out, in]`), read through a transposed view.
    Candle {
        weight: Tensor,
        bias: Option<Tensor>,
    },
    /// oneDNN on a weight packed once at load (the checkpoint tensor is dropped).
    OneDnn(Arc<PackedLinear>),
}

/// `y = act(x Wᵀ + b)` over the last dimension.
#[derive(Debug, Clone)]
pub struct Linear {
    kernel: Kernel,
    epilogue: Epilogue,
    out_dim: usize,
}

impl Linear {
    /// Wraps `weight` `[out, in]` (and `bias` `[out]`) for `backend`; oneDNN packs it here.
    pub fn new(
        weight: Tensor,
        bias: Option<Tensor>,
        epilogue: Epilogue,
        backend: Backend,
    ) -> Result<Self> {
        let out_dim = weight.dim(0)?;
        let kernel = match backend {
            Backend::OneDnn(lib) if weight.device().is_cpu() => Kernel::OneDnn(Arc::new(
                PackedLinear::new(lib, &weight, bias, epilogue == Epilogue::GeluErf)?,
            )),
            _ => Kernel::Candle { weight, bias },
        };
        Ok(Self {
            kernel,
            epilogue,
            out_dim,
        })
    }

    /// Loads `{prefix}.weight` `[out, in]` and, when `bias`, `{prefix}.bias` `[out]`.
    pub fn load(
        vb: VarBuilder,
        in_dim: usize,
        out_dim: usize,
        bias: bool,
        backend: Backend,
    ) -> Result<Self> {
        let (weight, bias) = load_parts(&vb, in_dim, out_dim, bias)?;
        Self::new(weight, bias, Epilogue::None, backend)
    }

    /// Several projections of the same input stored side by side (`q`/`k`/`v`, `gate`/`up`) as one product
    /// whose output columns are the parts in order: one pass over the input instead of one per part.
    pub fn load_fused(
        vb: VarBuilder,
        prefixes: &[&str],
        in_dim: usize,
        out_dims: &[usize],
        bias: bool,
        backend: Backend,
    ) -> Result<Self> {
        let mut ws = Vec::new();
        let mut bs = Vec::new();
        for (p, &o) in prefixes.iter().zip(out_dims) {
            let (w, b) = load_parts(&vb.pp(*p), in_dim, o, bias)?;
            ws.push(w);
            bs.extend(b);
        }
        let weight = Tensor::cat(&ws, 0)?;
        drop(ws);
        let bias = if bias {
            Some(Tensor::cat(&bs, 0)?)
        } else {
            None
        };
        Self::new(weight, bias, Epilogue::None, backend)
    }

    pub fn with_epilogue(
        vb: VarBuilder,
        in_dim: usize,
        out_dim: usize,
        epilogue: Epilogue,
        backend: Backend,
    ) -> Result<Self> {
        let (weight, bias) = load_parts(&vb, in_dim, out_dim, true)?;
        Self::new(weight, bias, epilogue, backend)
    }

    pub fn out_dim(&self) -> usize {
        self.out_dim
    }

    /// The oneDNN implementation that serves `rows` rows, or "candle".
    pub fn implementation(&self, rows: usize) -> Result<String> {
        match &self.kernel {
            Kernel::Candle { .. } => Ok("candle".into()),
            Kernel::OneDnn(p) => p.implementation(rows),
        }
    }
}

fn load_parts(
    vb: &VarBuilder,
    in_dim: usize,
    out_dim: usize,
    bias: bool,
) -> Result<(Tensor, Option<Tensor>)> {
    let weight = vb.get((out_dim, in_dim), "weight")?;
    let bias = if bias {
        Some(vb.get(out_dim, "bias")?)
    } else {
        None
    };
    Ok((weight, bias))
}

impl Module for Linear {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let dims = x.dims().to_vec();
        let in_dim = *dims
            .last()
            .expect("Linear input has at least one dimension");
        let rows: usize = dims[..dims.len() - 1].iter().product();
        let x2 = x.reshape((rows, in_dim))?;
        let y = match &self.kernel {
            Kernel::Candle { weight, bias } => {
                // The transposed view is handed to gemm as is: no copy of the weight.
                let y = x2.matmul(&weight.t()?)?;
                let y = match bias {
                    Some(b) => y.broadcast_add(b)?,
                    None => y,
                };
                match self.epilogue {
                    Epilogue::None => y,
                    Epilogue::GeluErf => y.gelu_erf()?,
                }
            }
            Kernel::OneDnn(p) => p.forward(&x2)?,
        };
        let mut out_dims = dims;
        *out_dims.last_mut().unwrap() = self.out_dim;
        y.reshape(out_dims)
    }
}

/// RMSNorm in transformers' order (spec §3.5, §7.1): normalise in f32, cast back to the input dtype, then
/// multiply by the weight in that dtype.
#[derive(Debug, Clone)]
pub struct RmsNorm {
    weight: Tensor,
    eps: f64,
}

impl RmsNorm {
    pub fn load(vb: VarBuilder, size: usize, eps: f64) -> Result<Self> {
        Ok(Self {
            weight: vb.get(size, "weight")?,
            eps,
        })
    }
}

impl Module for RmsNorm {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        if let Some(y) = super::fused::rms_norm(x, &self.weight, self.eps) {
            return y;
        }
        let dtype = x.dtype();
        if dtype == DType::F32 {
            // Same arithmetic as the general path, in one fused kernel.
            return candle_nn::ops::rms_norm(&x.contiguous()?, &self.weight, self.eps as f32);
        }
        let xf = x.to_dtype(DType::F32)?;
        let var = xf.sqr()?.mean_keepdim(D::Minus1)?;
        let normed = xf.broadcast_div(&(var + self.eps)?.sqrt()?)?;
        normed.to_dtype(dtype)?.broadcast_mul(&self.weight)
    }
}

/// `down(silu(gate(x)) · up(x))`: the SwiGLU MLP of both the vision blocks (with biases) and the decoder
/// layers (without), spec §3.5 and §4.2. Gate and up are one product (`[gate | up]` columns).
#[derive(Debug, Clone)]
pub struct GatedMlp {
    gate_up: Linear,
    down: Linear,
    intermediate: usize,
}

impl GatedMlp {
    /// Loads `{prefix}.gate_proj`, `up_proj` and `down_proj`.
    pub fn load(
        vb: VarBuilder,
        hidden: usize,
        intermediate: usize,
        bias: bool,
        backend: Backend,
    ) -> Result<Self> {
        Ok(Self {
            gate_up: Linear::load_fused(
                vb.clone(),
                &["gate_proj", "up_proj"],
                hidden,
                &[intermediate, intermediate],
                bias,
                backend,
            )?,
            down: Linear::load(vb.pp("down_proj"), intermediate, hidden, bias, backend)?,
            intermediate,
        })
    }
}

impl Module for GatedMlp {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let gu = self.gate_up.forward(x)?;
        if let Some(h) = super::fused::silu_mul(&gu, self.intermediate) {
            return self.down.forward(&h?);
        }
        let g = gu.narrow(D::Minus1, 0, self.intermediate)?.silu()?;
        let u = gu.narrow(D::Minus1, self.intermediate, self.intermediate)?;
        self.down.forward(&(g * u)?)
    }
}
