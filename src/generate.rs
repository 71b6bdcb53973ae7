//! The decoding loop: greedy or seeded sampling (temperature, top-k, top-p), optional repetition penalty,
//! stop ids, and a per-token callback for streaming (spec §2.4, §4.5).

use crate::error::Result;
use crate::model::{DecodeState, Qwen25VL};
use candle_core::Tensor;
use candle_transformers::generation::{LogitsProcessor, Sampling};

/// How to pick each token. `temperature == 0` means greedy, as in the OpenAI API.
#[derive(Debug, Clone, PartialEq)]
pub struct SamplingParams {
    pub max_new_tokens: usize,
    pub temperature: f64,
    pub top_p: Option<f64>,
    pub top_k: Option<usize>,
    /// 1.0 disables it. The hub generation config of Qwen2.5-VL sets 1.05 (spec §2.4).
    pub repetition_penalty: f32,
    pub seed: u64,
    pub stop_ids: Vec<u32>,
    /// Record each kept token's log-probability and this many top alternatives (OpenAI `logprobs`,
    /// `top_logprobs`); None records nothing.
    pub logprobs: Option<usize>,
}

impl Default for SamplingParams {
    fn default() -> Self {
        Self {
            max_new_tokens: 32,
            temperature: 0.0,
            top_p: None,
            top_k: None,
            repetition_penalty: 1.0,
            seed: 0,
            stop_ids: vec![],
            logprobs: None,
        }
    }
}

impl SamplingParams {
    fn sampling(&self) -> Sampling {
        // A temperature this small only sharpens the distribution onto its top token (and dividing logits by
        // it overflows f32); a top_p this small keeps only the top token: both are greedy.
        const TINY: f64 = 1e-6;
        if self.temperature < TINY || self.top_k == Some(1) || self.top_p.is_some_and(|p| p < TINY)
        {
            return Sampling::ArgMax;
        }
        let temperature = self.temperature;
        match (self.top_k, self.top_p.filter(|p| *p < 1.0)) {
            (None, None) => Sampling::All { temperature },
            (Some(k), None) => Sampling::TopK { k, temperature },
            (None, Some(p)) => Sampling::TopP { p, temperature },
            (Some(k), Some(p)) => Sampling::TopKThenTopP { k, p, temperature },
        }
    }
}

/// Why generation ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FinishReason {
    /// A stop id was produced (it is not part of the returned tokens).
    Stop,
    /// `max_new_tokens` reached.
    Length,
    /// The callback asked to stop (client went away).
    Cancelled,
}

/// The log-probability of a generated token under the model's distribution at that step (the log-softmax of
/// the model's logits, before repetition penalty and temperature), and the most likely alternatives.
#[derive(Debug, Clone, PartialEq)]
pub struct TokenLogprob {
    pub token: u32,
    pub logprob: f32,
    /// `(token, logprob)`, most likely first.
    pub top: Vec<(u32, f32)>,
}

#[derive(Debug, Clone)]
pub struct Generation {
    pub tokens: Vec<u32>,
    pub finish: FinishReason,
    /// One entry per token of `tokens` when `SamplingParams::logprobs` is set.
    pub logprobs: Vec<TokenLogprob>,
}

/// Log-softmax of `logits` at `token`, and the `k` most likely tokens with theirs.
pub fn token_logprob(logits: &[f32], token: u32, k: usize) -> TokenLogprob {
    let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let lse = max
        + logits
            .iter()
            .map(|&x| ((x - max) as f64).exp())
            .sum::<f64>()
            .ln() as f32;
    let mut top: Vec<(u32, f32)> = Vec::with_capacity(k);
    if k > 0 {
        let mut idx: Vec<u32> = (0..logits.len() as u32).collect();
        let k = k.min(idx.len());
        idx.select_nth_unstable_by(k - 1, |&a, &b| {
            logits[b as usize].total_cmp(&logits[a as usize])
        });
        idx.truncate(k);
        idx.sort_by(|&a, &b| logits[b as usize].total_cmp(&logits[a as usize]));
        top = idx
            .into_iter()
            .map(|i| (i, logits[i as usize] - lse))
            .collect();
    }
    TokenLogprob {
        token,
        logprob: logits
            .get(token as usize)
            .map_or(f32::NEG_INFINITY, |&x| x - lse),
        top,
    }
}

/// The repetition penalty of `candle_transformers::utils::apply_repeat_penalty` (a logit of a token already
/// seen is divided by `penalty` when non-negative, multiplied when negative) computed where `logits` lie, so
/// that on a GPU the vocabulary's logits never cross to the host: only the seen ids go up.
fn penalize_on_device(logits: &Tensor, penalty: f32, seen: &[u32]) -> candle_core::Result<Tensor> {
    let vocab = logits.dim(0)? as u32;
    let mut ids: Vec<u32> = seen.iter().copied().filter(|&t| t < vocab).collect();
    ids.sort_unstable();
    ids.dedup();
    if ids.is_empty() {
        return Ok(logits.clone());
    }
    let idx = Tensor::new(ids.as_slice(), logits.device())?;
    let vals = logits.index_select(&idx, 0)?;
    // A tensor, not a scalar: candle turns `x / scalar` into `x * (1 / scalar)`, which rounds differently.
    let p = Tensor::new(&[penalty], logits.device())?;
    let penalized = vals
        .ge(0f32)?
        .where_cond(&vals.broadcast_div(&p)?, &vals.broadcast_mul(&p)?)?;
    logits.scatter(&idx, &penalized, 0)
}

/// Refuses logits with a NaN or an infinity: sampling from them would answer token 0 again and again
/// (`"!!!!"`) as if nothing were wrong. One sum over the vocabulary (NaN and ±inf survive it; the logits of a
/// real model are far below f32's range), and only that scalar leaves a GPU.
fn check_finite(logits: &Tensor, step: usize) -> Result<()> {
    let sum = logits
        .to_dtype(candle_core::DType::F32)?
        .sum_all()?
        .to_scalar::<f32>()?;
    if sum.is_finite() {
        return Ok(());
    }
    Err(crate::Error::Checkpoint(format!(
        "the model produced NaN or infinite logits at generation step {step}: the checkpoint's weights or \
         configs hold non-finite or out-of-range values (check them with safetensors), or the compute dtype \
         overflowed (try --dtype f32)"
    )))
}

/// Generates from the logits of the last prompt position. `context` is the prompt's ids (for the repetition
/// penalty). `on_token` sees each kept token and returns `false` to cancel.
pub fn generate(
    model: &Qwen25VL,
    state: &mut DecodeState,
    first_logits: Tensor,
    context: &[u32],
    params: &SamplingParams,
    mut on_token: impl FnMut(u32) -> bool,
) -> Result<Generation> {
    let sampling = params.sampling();
    let mut proc = LogitsProcessor::from_sampling(params.seed, sampling.clone());
    let mut tokens = Vec::new();
    let mut seen: Vec<u32> = context.to_vec();
    let mut logits = first_logits;
    let mut finish = FinishReason::Length;
    let mut logprobs = Vec::new();
    for step in 0..params.max_new_tokens {
        check_finite(&logits, step)?;
        let raw = match params.logprobs {
            Some(_) => Some(logits.to_vec1::<f32>()?),
            None => None,
        };
        let on_gpu = crate::backend::device::device_path(logits.device());
        if params.repetition_penalty != 1.0 {
            logits = if on_gpu {
                penalize_on_device(&logits, params.repetition_penalty, &seen)?
            } else {
                candle_transformers::utils::apply_repeat_penalty(
                    &logits,
                    params.repetition_penalty,
                    &seen,
                )?
            };
        }
        let tok = match (on_gpu, &sampling) {
            // Greedy on a GPU: only the chosen id crosses to the host.
            (true, Sampling::ArgMax) => logits.argmax(0)?.to_scalar::<u32>()?,
            (true, _) => proc.sample(&logits.to_device(&candle_core::Device::Cpu)?)?,
            (false, _) => proc.sample(&logits)?,
        };
        if params.stop_ids.contains(&tok) {
            finish = FinishReason::Stop;
            break;
        }
        tokens.push(tok);
        seen.push(tok);
        if let (Some(raw), Some(k)) = (&raw, params.logprobs) {
            logprobs.push(token_logprob(raw, tok, k));
        }
        if !on_token(tok) {
            finish = FinishReason::Cancelled;
            break;
        }
        if step + 1 < params.max_new_tokens {
            logits = model.decode_step(tok, state)?;
        }
    }
    Ok(Generation {
        tokens,
        finish,
        logprobs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    /// The device-side penalty gives candle's host-side one bit for bit (here both on the CPU), repeated and
    /// out-of-vocabulary ids included.
    #[test]
    fn the_device_penalty_is_candles_penalty() {
        let logits: Vec<f32> = (0..50).map(|i| (i as f32 - 20.3) * 0.77).collect();
        let t = Tensor::new(logits.as_slice(), &Device::Cpu).unwrap();
        for (penalty, seen) in [
            (1.05f32, vec![3u32, 3, 20, 49, 7]),
            (1.3, vec![0, 26, 26, 26]),
            (0.9, vec![]),
        ] {
            let want = candle_transformers::utils::apply_repeat_penalty(&t, penalty, &seen)
                .unwrap()
                .to_vec1::<f32>()
                .unwrap();
            let mut with_oov = seen.clone();
            with_oov.push(1000);
            let got = penalize_on_device(&t, penalty, &with_oov)
                .unwrap()
                .to_vec1::<f32>()
                .unwrap();
            assert_eq!(
                want.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                got.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                "penalty {penalty}, seen {seen:?}"
            );
        }
    }
}
