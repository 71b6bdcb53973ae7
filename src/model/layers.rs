//! The two building blocks every other module uses: [`Linear`] and [`RmsNorm`].
//!
//! Every matrix product of the model goes through [`Linear`], so a faster backend (pre-packed weights, oneDNN
//! bf16 on AMX) or another weight storage (bf16 weights widened for f32 products) can be plugged in at this
//! one seam without touching model code.

use crate::backend::int8::{ExactInputs, Int8Linear, Quantize};
use crate::backend::onednn::PackedLinear;
use crate::backend::widening::WideningLinear;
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

/// How every [`Linear`] of a model is built: the backend of its products, the dtype they compute in, and the
/// dtype its weight is kept in (the compute dtype, or bf16/f16 widened at each f32 product).
#[derive(Debug, Clone, Copy)]
pub struct Products {
    pub backend: Backend,
    pub compute: DType,
    pub storage: DType,
    /// int8 weights (`--quantize int8`, CPU only).
    pub quantize: Quantize,
    /// Under int8, the input channels whose weight columns stay f32 (set by [`Products::reading`]).
    pub exact_inputs: ExactInputs,
}

impl Products {
    /// Weights kept in the compute dtype.
    pub fn new(backend: Backend, compute: DType) -> Self {
        Self {
            backend,
            compute,
            storage: compute,
            quantize: Quantize::None,
            exact_inputs: ExactInputs::default(),
        }
    }

    /// `self` for the products that read `norm`'s output (in `repeat` copies side by side): under int8 the
    /// weight columns of the norm's largest gains stay f32 ([`ExactInputs`]), since those channels are the
    /// activations' outliers.
    pub fn reading(mut self, norm: &RmsNorm, repeat: usize) -> Result<Self> {
        if self.quantize == Quantize::Int8 {
            let gain = norm.weight.to_dtype(DType::F32)?.to_vec1::<f32>()?;
            self.exact_inputs = ExactInputs::from_gain(&gain, repeat);
        }
        Ok(self)
    }

    /// `self` for the q/k/v product that reads `norm`'s output: as [`Self::reading`], but under int8 it stays
    /// unquantized where the norm has outlier gains (any [`ExactInputs`]). Those gains make q and k large
    /// along a few channels, so the softmax over their products is sharp and multiplies every error of q and
    /// k, and int8's (several times bf16's, in the other channels) then changes which keys win; keeping this
    /// one product unquantized is what brought int8's greedy tokens to the bf16 yardstick's on such a
    /// checkpoint (measured: docs/performance.md, int8). Without such gains it stays int8.
    pub fn attention_input(self, norm: &RmsNorm) -> Result<Self> {
        let products = self.reading(norm, 1)?;
        if products.quantize == Quantize::Int8 && !products.exact_inputs.is_empty() {
            tracing::debug!(
                "int8: a q/k/v product stays unquantized (its norm has {} outlier gains)",
                products.exact_inputs.channels().count()
            );
            return Ok(products.unquantized());
        }
        Ok(products)
    }

    /// `self` without quantization: for the few weights kept in the compute dtype (the patch embedding).
    pub fn unquantized(mut self) -> Self {
        self.quantize = Quantize::None;
        self
    }

    /// Whether weights stay narrower than the products and are widened at each one.
    pub fn widens(&self) -> bool {
        self.compute == DType::F32 && matches!(self.storage, DType::BF16 | DType::F16)
    }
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
    /// A bf16/f16 weight kept as stored, widened for f32 products (on either backend).
    Widening(Arc<WideningLinear>),
    /// An int8 weight with a scale per output channel (`--quantize int8`).
    Int8(Arc<Int8Linear>),
}

/// `y = act(x Wᵀ + b)` over the last dimension.
#[derive(Debug, Clone)]
pub struct Linear {
    kernel: Kernel,
    epilogue: Epilogue,
    out_dim: usize,
}

impl Linear {
    /// Wraps `weight` `[out, in]` (and `bias` `[out]`) for `products`: kept in the storage dtype and widened
    /// at each product when [`Products::widens`], else converted to the compute dtype (and packed here on
    /// oneDNN).
    pub fn new(
        weight: Tensor,
        bias: Option<Tensor>,
        epilogue: Epilogue,
        products: Products,
    ) -> Result<Self> {
        let out_dim = weight.dim(0)?;
        let gelu = epilogue == Epilogue::GeluErf;
        let cpu = !crate::backend::device::device_path(weight.device());
        let kernel = if products.quantize == Quantize::Int8 && cpu {
            let bias = bias.map(|b| b.to_dtype(products.compute)).transpose()?;
            Kernel::Int8(Arc::new(Int8Linear::with_exact_inputs(
                &weight,
                bias,
                gelu,
                products.backend,
                products.exact_inputs,
            )?))
        } else if products.widens() && weight.device().is_cpu() {
            let weight = weight.to_dtype(products.storage)?;
            Kernel::Widening(Arc::new(WideningLinear::new(
                weight,
                bias,
                gelu,
                products.backend,
            )?))
        } else {
            let weight = weight.to_dtype(products.compute)?;
            let bias = bias.map(|b| b.to_dtype(products.compute)).transpose()?;
            match products.backend {
                Backend::OneDnn(lib) if weight.device().is_cpu() => {
                    Kernel::OneDnn(Arc::new(PackedLinear::new(lib, &weight, bias, gelu)?))
                }
                _ => Kernel::Candle { weight, bias },
            }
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
        products: Products,
    ) -> Result<Self> {
        let (weight, bias) = load_parts(&vb, in_dim, out_dim, bias, products)?;
        Self::new(weight, bias, Epilogue::None, products)
    }

    /// Several projections of the same input stored side by side (`q`/`k`/`v`, `gate`/`up`) as one product
    /// whose output columns are the parts in order: one pass over the input instead of one per part.
    pub fn load_fused(
        vb: VarBuilder,
        prefixes: &[&str],
        in_dim: usize,
        out_dims: &[usize],
        bias: bool,
        products: Products,
    ) -> Result<Self> {
        let mut ws = Vec::new();
        let mut bs = Vec::new();
        for (p, &o) in prefixes.iter().zip(out_dims) {
            let (w, b) = load_parts(&vb.pp(*p), in_dim, o, bias, products)?;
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
        Self::new(weight, bias, Epilogue::None, products)
    }

    pub fn with_epilogue(
        vb: VarBuilder,
        in_dim: usize,
        out_dim: usize,
        epilogue: Epilogue,
        products: Products,
    ) -> Result<Self> {
        let (weight, bias) = load_parts(&vb, in_dim, out_dim, true, products)?;
        Self::new(weight, bias, epilogue, products)
    }

    /// A product on an int8 weight that is also used elsewhere (the tied LM head and its token embeddings).
    pub fn from_int8(weight: Arc<Int8Linear>, epilogue: Epilogue, out_dim: usize) -> Self {
        Self {
            kernel: Kernel::Int8(weight),
            epilogue,
            out_dim,
        }
    }

    pub fn out_dim(&self) -> usize {
        self.out_dim
    }

    /// The oneDNN implementation that serves `rows` rows, or "candle".
    pub fn implementation(&self, rows: usize) -> Result<String> {
        match &self.kernel {
            Kernel::Candle { .. } => Ok("candle".into()),
            Kernel::OneDnn(p) => p.implementation(rows),
            Kernel::Widening(w) => Ok(w.implementation(rows)),
            Kernel::Int8(q) => Ok(q.implementation(rows)),
        }
    }

    /// The dtype the weight is kept in.
    pub fn storage_dtype(&self) -> DType {
        match &self.kernel {
            Kernel::Candle { weight, .. } => weight.dtype(),
            Kernel::OneDnn(p) => p.dtype(),
            Kernel::Widening(w) => w.storage_dtype(),
            Kernel::Int8(_) => DType::U8,
        }
    }
}

/// The weight in the storage dtype (converted from the checkpoint's as it is read), the bias in the compute
/// dtype.
fn load_parts(
    vb: &VarBuilder,
    in_dim: usize,
    out_dim: usize,
    bias: bool,
    products: Products,
) -> Result<(Tensor, Option<Tensor>)> {
    let weight = vb.get_with_hints_dtype(
        (out_dim, in_dim),
        "weight",
        Default::default(),
        products.storage,
    )?;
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
            Kernel::Widening(w) => w.forward(&x2)?,
            Kernel::Int8(q) => q.forward(&x2)?,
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
    /// Loads `{prefix}.gate_proj`, `up_proj` and `down_proj`; the input is `norm`'s output.
    pub fn load(
        vb: VarBuilder,
        hidden: usize,
        intermediate: usize,
        bias: bool,
        products: Products,
        norm: &RmsNorm,
    ) -> Result<Self> {
        Ok(Self {
            gate_up: Linear::load_fused(
                vb.clone(),
                &["gate_proj", "up_proj"],
                hidden,
                &[intermediate, intermediate],
                bias,
                products.reading(norm, 1)?,
            )?,
            down: Linear::load(vb.pp("down_proj"), intermediate, hidden, bias, products)?,
            intermediate,
        })
    }
}

/// Under int8 (the mode for machines short of memory), f32 elements the `[gate | up]` block and its activation
/// may take at once (512 MiB): a decoder prefill's MLP (2,800 × 3 × 18,944 elements, 637 MB) runs in two
/// blocks of rows instead of one; a 1080p screenshot's vision MLP (10,764 × 3 × 3,420) stays one. Elsewhere the
/// MLP is one block: fewer rows per product cost oneDNN 10-15 % of its speed (`int8_speed`, 5,382 vs 10,764
/// rows, AMD EPYC Zen 3), which int8 pays only where the intermediate is largest.
pub const MLP_BLOCK_ELEMENTS: usize = 128 << 20;

impl GatedMlp {
    /// Rows per block for `rows` rows: all of them, or under int8 the fewest even blocks within
    /// [`MLP_BLOCK_ELEMENTS`] (at least 256 rows each).
    fn block_rows(&self, rows: usize) -> usize {
        if self.gate_up.storage_dtype() != DType::U8 {
            return rows;
        }
        let per_row = 3 * self.intermediate.max(1);
        let blocks = (rows * per_row).div_ceil(MLP_BLOCK_ELEMENTS).max(1);
        rows.div_ceil(blocks).max(256)
    }

    /// `x`'s rows in blocks of `block` (one block when it has no more), joined.
    fn forward_in_blocks(&self, x: &Tensor, block: usize) -> Result<Tensor> {
        let rows = x.dim(0)?;
        if rows <= block || x.rank() != 2 {
            return self.forward_rows(x);
        }
        let parts = (0..rows)
            .step_by(block)
            .map(|r| self.forward_rows(&x.narrow(0, r, block.min(rows - r))?))
            .collect::<Result<Vec<_>>>()?;
        Tensor::cat(&parts, 0)
    }

    fn forward_rows(&self, x: &Tensor) -> Result<Tensor> {
        let gu = self.gate_up.forward(x)?;
        if let Some(h) = super::fused::silu_mul(&gu, self.intermediate) {
            return self.down.forward(&h?);
        }
        let g = gu.narrow(D::Minus1, 0, self.intermediate)?.silu()?;
        let u = gu.narrow(D::Minus1, self.intermediate, self.intermediate)?;
        self.down.forward(&(g * u)?)
    }
}

impl Module for GatedMlp {
    /// Rows are independent: under int8 many rows run in blocks (see [`MLP_BLOCK_ELEMENTS`]), joined at the
    /// end.
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        self.forward_in_blocks(x, self.block_rows(x.dim(0)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::widening::{set_tile_elements, DOT_MAX_ROWS};
    use crate::test_util::{max_abs, max_diff, rand};

    /// Under int8 a q/k/v product stays unquantized (its weight in the storage dtype, its results those of
    /// the unquantized product) exactly where the norm before it has outlier gains; the others and every
    /// product without int8 are as before.
    #[test]
    fn attention_inputs_of_outlier_gains_stay_unquantized() {
        let (out, inp) = (48, 64);
        let w = rand(&[out, inp], 3, 1);
        let x = rand(&[DOT_MAX_ROWS + 3, inp], 4, 1);
        let norm = |gain: Vec<f32>| RmsNorm {
            weight: Tensor::from_vec(gain, inp, &candle_core::Device::Cpu).unwrap(),
            eps: 1e-6,
        };
        let plain = norm(vec![1.0; inp]);
        let mut gains = vec![1.0; inp];
        gains[7] = 40.0;
        let outlying = norm(gains);
        for backend in Backend::available() {
            let f32_products = Products::new(backend, DType::F32);
            let int8 = Products {
                quantize: Quantize::Int8,
                ..f32_products
            };
            let kept = int8.attention_input(&outlying).unwrap();
            assert_eq!(kept.quantize, Quantize::None, "{}", backend.name());
            assert_eq!(
                int8.attention_input(&plain).unwrap().quantize,
                Quantize::Int8
            );
            assert_eq!(
                f32_products.attention_input(&outlying).unwrap().quantize,
                Quantize::None
            );
            // The other products reading the same norm stay int8, with the gain's channel exact.
            let other = int8.reading(&outlying, 1).unwrap();
            assert_eq!(other.quantize, Quantize::Int8);
            assert_eq!(other.exact_inputs.channels().collect::<Vec<_>>(), [7]);
            let want = Linear::new(w.clone(), None, Epilogue::None, f32_products).unwrap();
            let got = Linear::new(w.clone(), None, Epilogue::None, kept).unwrap();
            assert_eq!(got.storage_dtype(), DType::F32);
            let quantized = Linear::new(w.clone(), None, Epilogue::None, other).unwrap();
            assert_eq!(quantized.storage_dtype(), DType::U8);
            let e = want.forward(&x).unwrap();
            assert_eq!(max_diff(&got.forward(&x).unwrap(), &e), 0.0);
            assert!(max_diff(&quantized.forward(&x).unwrap(), &e) > 0.0);
        }
    }

    /// bf16 weights widened for f32 products give the f32 `Linear`'s results on the widened weights: bit for
    /// bit where the same f32 product runs (candle, one tile), within f32 rounding where the sums run in
    /// another order (candle's narrower products of several tiles, the in-register kernel of decode, oneDNN's
    /// products of packed tiles).
    #[test]
    fn widened_bf16_weights_give_the_f32_results() {
        let (out, inp) = (70, 45);
        // bf16-representable f32 values: what an f32 run of a bf16 checkpoint computes with.
        let w = rand(&[out, inp], 1, 1)
            .to_dtype(DType::BF16)
            .unwrap()
            .to_dtype(DType::F32)
            .unwrap();
        let b = rand(&[out], 2, 1);
        for backend in Backend::available() {
            let f32_products = Products::new(backend, DType::F32);
            let widened = Products {
                storage: DType::BF16,
                ..f32_products
            };
            assert!(widened.widens() && !f32_products.widens());
            for epilogue in [Epilogue::None, Epilogue::GeluErf] {
                let want = Linear::new(w.clone(), Some(b.clone()), epilogue, f32_products).unwrap();
                let got = Linear::new(w.clone(), Some(b.clone()), epilogue, widened).unwrap();
                assert_eq!(got.storage_dtype(), DType::BF16);
                assert_eq!(want.storage_dtype(), DType::F32);
                for tile in [0, 45 * 16] {
                    set_tile_elements(tile); // 0: one tile; 45·16: five tiles of 16 channels
                    for rows in [1usize, DOT_MAX_ROWS, DOT_MAX_ROWS + 1, 33] {
                        let x = rand(&[rows, inp], rows as u64, 1);
                        let (g, e) = (got.forward(&x).unwrap(), want.forward(&x).unwrap());
                        assert_eq!(g.dtype(), DType::F32);
                        assert_eq!(g.dims(), e.dims());
                        let d = max_diff(&g, &e) / max_abs(&e);
                        // One tile on candle is candle's own f32 product; with several, candle's gemm
                        // blocks the narrower products differently (sums in another order).
                        let exact =
                            matches!(backend, Backend::Candle) && rows > DOT_MAX_ROWS && tile == 0;
                        if exact {
                            assert_eq!(
                                d,
                                0.0,
                                "{} {epilogue:?} rows {rows} tile {tile}",
                                backend.name()
                            );
                        } else {
                            assert!(
                                d < 1e-6,
                                "{} {epilogue:?} rows {rows} tile {tile}: {d}",
                                backend.name()
                            );
                        }
                    }
                    set_tile_elements(0);
                }
                // A 3-D input and zero rows.
                let x = rand(&[2, 5, inp], 9, 1);
                assert_eq!(got.forward(&x).unwrap().dims(), &[2, 5, out]);
                let empty = Tensor::zeros((0, inp), DType::F32, &candle_core::Device::Cpu).unwrap();
                assert_eq!(got.forward(&empty).unwrap().dims(), &[0, out]);
            }
            // f16 storage widens too.
            let f16 = Products {
                storage: DType::F16,
                ..f32_products
            };
            let got = Linear::new(w.clone(), None, Epilogue::None, f16).unwrap();
            let want = Linear::new(
                w.to_dtype(DType::F16)
                    .unwrap()
                    .to_dtype(DType::F32)
                    .unwrap(),
                None,
                Epilogue::None,
                f32_products,
            )
            .unwrap();
            let x = rand(&[9, inp], 3, 1);
            let (g, e) = (got.forward(&x).unwrap(), want.forward(&x).unwrap());
            assert!(max_diff(&g, &e) / max_abs(&e) < 1e-6);
        }
    }

    /// The MLP's blocks of rows give the one-block results on every backend and weight kind (the last block
    /// shorter, down to decode's few rows).
    #[test]
    fn mlp_blocks_of_rows_give_the_whole_pass() {
        let (hidden, inter) = (48, 40);
        let gu = rand(&[2 * inter, hidden], 4, 1);
        let down = rand(&[hidden, inter], 5, 1);
        for backend in Backend::available() {
            let f32_products = Products::new(backend, DType::F32);
            let widened = Products {
                storage: DType::BF16,
                ..f32_products
            };
            let int8 = Products {
                quantize: Quantize::Int8,
                ..f32_products
            };
            for (products, tolerance) in [(f32_products, 1e-6), (widened, 1e-6), (int8, 3e-2)] {
                let mlp_of = |intermediate| GatedMlp {
                    gate_up: Linear::new(gu.clone(), None, Epilogue::None, products).unwrap(),
                    down: Linear::new(down.clone(), None, Epilogue::None, products).unwrap(),
                    intermediate,
                };
                let mlp = mlp_of(inter);
                let x = rand(&[38, hidden], 6, 1);
                // Blocks at the 7B shapes (only the intermediate size counts): under int8 a 2,800-token
                // prefill (18,944: 159 M elements) is two blocks of 1,400, a 1080p vision pass (3,420 × 10,764
                // patches: 110 M) one block, and no block is under 256 rows; the other paths keep one block.
                let int8 = products.quantize == Quantize::Int8;
                let at = |intermediate, rows| mlp_of(intermediate).block_rows(rows);
                assert_eq!(at(18_944, 2_800), if int8 { 1_400 } else { 2_800 });
                assert_eq!(at(3_420, 10_764), 10_764);
                assert_eq!(at(18_944, 100_000), if int8 { 2_326 } else { 100_000 });
                assert_eq!(mlp.block_rows(38), if int8 { 256 } else { 38 });
                let whole = mlp.forward_rows(&x).unwrap();
                let blocks = mlp.forward_in_blocks(&x, 7).unwrap();
                assert_eq!(blocks.dims(), whole.dims());
                let d = max_diff(&blocks, &whole) / max_abs(&whole);
                assert!(d < tolerance, "{} {products:?}: {d}", backend.name());
            }
        }
    }
}
