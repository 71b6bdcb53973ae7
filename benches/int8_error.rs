//! The error of `--quantize int8` on a real-size checkpoint: one GTA1 grounding prompt on a screenshot, run by
//! the unquantized model (the default `--weights-dtype`, products on the default backend) and by the int8 one,
//! the int8 model teacher-forced along the unquantized model's greedy tokens. Prints the per-row cosine of the
//! logits (the prompt's last position and every decode step), top-1 agreement per step, both answers and the
//! distance between their points in resized pixels (when both have one).
//!
//!     cargo bench --bench int8_error -- --model DIR --image SCREENSHOT [--steps 16] [--against bf16]
//!         [--reference FILE]
//!
//! `--against bf16` compares bf16 products (unquantized) instead of int8: how sensitive the checkpoint itself is
//! to a perturbation of that size, the yardstick for the int8 figures (on candle where oneDNN has no bf16
//! products on this CPU).
//! `--reference FILE` reads the unquantized run from FILE, or runs it and writes it there when FILE does not
//! exist: several comparisons against one reference run it once (a FILE holds one model, image and --steps).
//! The two models are loaded one after the other (never both in memory).

use candle_core::{DType, Tensor};
use gta1::backend::int8::Quantize;
use gta1::backend::{configure_threads, BackendKind, DTypeChoice, WeightsChoice};
use gta1::grounding::profile::Profile;
use gta1::grounding::Grounder;
use gta1::model::Compute;
use gta1::pipeline::CacheConfig;
use gta1::preprocess::PixelBudget;
use std::path::PathBuf;

struct Run {
    logits: Vec<Vec<f32>>,
    tokens: Vec<u32>,
    answer: String,
}

fn run(
    dir: &std::path::Path,
    image: &[u8],
    quantize: Quantize,
    dtype: DTypeChoice,
    forced: Option<&[u32]>,
    steps: usize,
) -> Run {
    let resolve = |backend| {
        Compute::resolve(
            gta1::backend::device::DeviceChoice::Cpu,
            backend,
            dtype,
            WeightsChoice::Auto,
        )
    };
    // bf16 products where the CPU has none on oneDNN: candle's emulation (slow, but the same rounding). Any
    // other failure is the run's own.
    let compute = match resolve(BackendKind::Auto) {
        Err(e) if matches!(dtype, DTypeChoice::Bf16) => {
            eprintln!("{e}: comparing on candle instead");
            resolve(BackendKind::Candle)
        }
        other => other,
    }
    .unwrap()
    .with_quantize(quantize)
    .unwrap();
    let profile = Profile::load("gta1-7b").unwrap();
    let g = Grounder::load(
        dir,
        profile,
        &compute,
        CacheConfig {
            image_entries: 0,
            prefix_bytes: 0,
        },
    )
    .unwrap();
    let p = &g.pipeline;
    let budget = PixelBudget {
        min_pixels: g.profile.min_pixels,
        max_pixels: g.profile.max_pixels,
    };
    let img = p.inspect(image, budget).unwrap();
    let prompt = p
        .prompt(
            &g.messages("click the blue Save button", img.resized),
            std::slice::from_ref(&img),
        )
        .unwrap();
    let input = p.processor.process_bytes(image, budget).unwrap();
    let rows = input.grid_thw.iter().product::<usize>();
    let pv = Tensor::from_slice(
        &input.pixel_values,
        (rows, input.pixel_values.len() / rows),
        p.model.device(),
    )
    .unwrap();
    let t = std::time::Instant::now();
    let vis = p.model.encode_images(&pv, &[input.grid_thw]).unwrap();
    let ids = &prompt.input_ids;
    let pre = p
        .model
        .prefill(ids, Some(&vis), &[input.grid_thw], ids.len() + steps + 1)
        .unwrap();
    let mut logits = vec![p.model.last_logits(&pre).unwrap().to_vec1::<f32>().unwrap()];
    let mut state = pre.state;
    let mut tokens = Vec::new();
    for i in 0..steps {
        let own = argmax(logits.last().unwrap());
        let tok = forced.map_or(own, |f| f[i]);
        tokens.push(own);
        let l = p.model.decode_step(tok, &mut state).unwrap();
        logits.push(l.to_dtype(DType::F32).unwrap().to_vec1::<f32>().unwrap());
    }
    tokens.push(argmax(logits.last().unwrap()));
    let answer = p.decode(&tokens).unwrap();
    eprintln!(
        "{} {:?}: {} prompt tokens, {:.1} s, weights {:?} ({})",
        quantize.name(),
        p.model.dtype(),
        ids.len(),
        t.elapsed().as_secs_f64(),
        p.model.storage_dtype(),
        p.model.backend().describe()
    );
    Run {
        logits,
        tokens,
        answer,
    }
}

impl Run {
    /// The unquantized run as little-endian words: steps + 1 tokens, the vocabulary size, the logits rows,
    /// the answer's bytes (`--reference`: the same reference for several comparisons).
    fn write(&self, path: &std::path::Path) {
        let mut b = Vec::new();
        let vocab = self.logits[0].len() as u32;
        for w in [self.tokens.len() as u32, vocab] {
            b.extend(w.to_le_bytes());
        }
        self.tokens.iter().for_each(|t| b.extend(t.to_le_bytes()));
        self.logits
            .iter()
            .flatten()
            .for_each(|v| b.extend(v.to_le_bytes()));
        b.extend(self.answer.as_bytes());
        std::fs::write(path, b).unwrap();
    }

    fn read(path: &std::path::Path) -> Self {
        let b = std::fs::read(path).unwrap();
        let short = || {
            format!(
                "{} is not a reference written by this bench",
                path.display()
            )
        };
        let word = |i: usize| {
            let w = b
                .get(i * 4..i * 4 + 4)
                .unwrap_or_else(|| panic!("{}", short()));
            u32::from_le_bytes(w.try_into().unwrap())
        };
        let (n, vocab) = (word(0) as usize, word(1) as usize);
        assert!(b.len() >= (2 + n + n * vocab) * 4, "{}", short());
        let tokens = (0..n).map(|i| word(2 + i)).collect();
        let logits = (0..n)
            .map(|r| {
                (0..vocab)
                    .map(|j| f32::from_bits(word(2 + n + r * vocab + j)))
                    .collect()
            })
            .collect();
        let answer = String::from_utf8(b[(2 + n + n * vocab) * 4..].to_vec()).unwrap();
        Run {
            logits,
            tokens,
            answer,
        }
    }
}

fn argmax(v: &[f32]) -> u32 {
    v.iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map(|(i, _)| i as u32)
        .unwrap()
}

fn cosine(a: &[f32], b: &[f32]) -> f64 {
    let (mut d, mut na, mut nb) = (0f64, 0f64, 0f64);
    for (&x, &y) in a.iter().zip(b) {
        d += x as f64 * y as f64;
        na += x as f64 * x as f64;
        nb += y as f64 * y as f64;
    }
    d / (na.sqrt() * nb.sqrt())
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let Some(model) = arg("--model") else {
        eprintln!(
            "usage: cargo bench --bench int8_error -- --model DIR --image SCREENSHOT [--steps 16] [--against bf16] [--reference FILE]"
        );
        return;
    };
    let image = std::fs::read(PathBuf::from(arg("--image").expect("--image"))).unwrap();
    let steps: usize = arg("--steps").map_or(16, |s| s.parse().unwrap());
    let threads = configure_threads(None);
    let dir = PathBuf::from(model);
    let (quantize, dtype) = match arg("--against").as_deref() {
        Some("bf16") => (Quantize::None, DTypeChoice::Bf16),
        _ => (Quantize::Int8, DTypeChoice::Auto),
    };
    let full = match arg("--reference").map(PathBuf::from) {
        Some(path) if path.exists() => Run::read(&path),
        Some(path) => {
            let full = run(&dir, &image, Quantize::None, DTypeChoice::Auto, None, steps);
            full.write(&path);
            full
        }
        None => run(&dir, &image, Quantize::None, DTypeChoice::Auto, None, steps),
    };
    assert_eq!(
        full.tokens.len(),
        steps + 1,
        "the reference holds another number of steps"
    );
    let forced: Vec<u32> = full.tokens[..steps].to_vec();
    let int8 = run(&dir, &image, quantize, dtype, Some(&forced), steps);
    let cos: Vec<f64> = full
        .logits
        .iter()
        .zip(&int8.logits)
        .map(|(a, b)| cosine(a, b))
        .collect();
    let agree = full
        .tokens
        .iter()
        .zip(&int8.tokens)
        .filter(|(a, b)| a == b)
        .count();
    let min = cos.iter().cloned().fold(f64::INFINITY, f64::min);
    let mean = cos.iter().sum::<f64>() / cos.len() as f64;
    let point = |s: &str| gta1::grounding::parse::parse_point(s).map(|p| (p.x, p.y));
    let distance = match (point(&full.answer), point(&int8.answer)) {
        (Some(a), Some(b)) => format!(
            "{:.1} resized px",
            ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
        ),
        _ => "n/a (no point in both answers)".into(),
    };
    println!(
        "{}",
        serde_json::json!({
            "cpu": std::fs::read_to_string("/proc/cpuinfo").ok().and_then(|c| c.lines().find(|l| l.starts_with("model name")).map(|l| l.split(':').nth(1).unwrap().trim().to_string())),
            "threads": threads,
            "rows": cos.len(),
            "logits_cosine_min": min,
            "logits_cosine_mean": mean,
            "logits_cosine_per_row": cos,
            "top1_agreement": format!("{agree}/{}", full.tokens.len()),
            "answer_unquantized": full.answer,
            "against": format!("{} {dtype:?}", quantize.name()),
            "answer_other": int8.answer,
            "point_distance": distance,
        })
    );
}
