//! The `gta1` command line: argument parsing and wiring only.

use clap::{Args, Parser, Subcommand};
use gta1::grounding::hub::{resolve_model, DEFAULT_MODEL};
use gta1::grounding::profile::{Profile, DEFAULT_PROFILE};
use gta1::grounding::{GroundOptions, GroundResult, Grounder};
use std::io::Read;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "gta1",
    version,
    about = "GUI grounding with Qwen2.5-VL-architecture models (GTA1, UI-TARS-1.5, Qwen2.5-VL)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Find the point an instruction refers to in a screenshot.
    Ground(Box<GroundArgs>),
    /// List the shipped model profiles.
    Models,
}

#[derive(Args)]
struct GroundArgs {
    /// Checkpoint directory or Hugging Face hub id.
    #[arg(long, env = "GTA1_MODEL", default_value = DEFAULT_MODEL)]
    model: String,
    /// Hub revision (branch, tag or commit) when --model is a hub id.
    #[arg(long, env = "GTA1_REVISION")]
    revision: Option<String>,
    /// Screenshot file (PNG, JPEG, WebP), or - for standard input.
    #[arg(long)]
    image: String,
    /// Profile name (see `gta1 models`) or path to a profile .toml; detected from the model when omitted.
    #[arg(long, env = "GTA1_PROFILE")]
    profile: Option<String>,
    #[arg(long)]
    max_pixels: Option<usize>,
    #[arg(long)]
    min_pixels: Option<usize>,
    #[arg(long)]
    max_new_tokens: Option<usize>,
    /// Compute dtype: f32 (default on CPU), bf16 or f16.
    #[arg(long, default_value = "f32")]
    dtype: String,
    /// Write the screenshot with the point marked.
    #[arg(long)]
    draw: Option<PathBuf>,
    /// Write what the model saw: resized.png, prompt.txt, inputs.safetensors.
    #[arg(long)]
    dump: Option<PathBuf>,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
    /// More instructions against the same screenshot (encoded once).
    #[arg(long = "instruction")]
    instructions: Vec<String>,
    /// A file with one instruction per line.
    #[arg(long)]
    instructions_file: Option<PathBuf>,
    /// The instruction, e.g. "click the blue Save button".
    instruction: Option<String>,
}

/// Exit statuses documented in the README.
const EXIT_NO_POINT: u8 = 3;
const EXIT_USAGE: u8 = 2;
const EXIT_FAILURE: u8 = 1;

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    match cli.command {
        Command::Models => {
            for p in Profile::builtin() {
                println!(
                    "{:<16} {:<40} max_pixels {:>9}  {:?} coordinates",
                    p.name,
                    p.hub_ids.join(", "),
                    p.max_pixels,
                    p.coordinates
                );
            }
            ExitCode::SUCCESS
        }
        Command::Ground(args) => match ground(*args) {
            Ok(code) => ExitCode::from(code),
            Err((code, msg)) => {
                eprintln!("error: {msg}");
                ExitCode::from(code)
            }
        },
    }
}

type CliResult<T> = Result<T, (u8, String)>;

fn usage<E: std::fmt::Display>(e: E) -> (u8, String) {
    (EXIT_USAGE, e.to_string())
}

fn classify(e: gta1::Error) -> (u8, String) {
    use gta1::Error::*;
    let code = match &e {
        Image(_) | Input(_) | Io { .. } | Config { .. } | Weights(_) | Prompt(_) => EXIT_USAGE,
        Candle(_) => EXIT_FAILURE,
    };
    (code, e.to_string())
}

fn ground(args: GroundArgs) -> CliResult<u8> {
    let mut instructions: Vec<String> = args.instruction.iter().cloned().collect();
    instructions.extend(args.instructions.iter().cloned());
    if let Some(f) = &args.instructions_file {
        let text = std::fs::read_to_string(f)
            .map_err(|e| usage(format!("cannot read {}: {e}", f.display())))?;
        instructions.extend(
            text.lines()
                .map(str::trim)
                .filter(|l| !l.is_empty())
                .map(String::from),
        );
    }
    if instructions.is_empty() {
        return Err(usage(
            "no instruction given: pass it as the last argument, e.g. \"click the Save button\"",
        ));
    }
    let bytes = if args.image == "-" {
        let mut b = Vec::new();
        std::io::stdin()
            .read_to_end(&mut b)
            .map_err(|e| usage(format!("cannot read the image from stdin: {e}")))?;
        b
    } else {
        std::fs::read(&args.image)
            .map_err(|e| usage(format!("cannot read image {}: {e}", args.image)))?
    };
    let dtype = match args.dtype.as_str() {
        "f32" => candle_core::DType::F32,
        "bf16" => candle_core::DType::BF16,
        "f16" => candle_core::DType::F16,
        other => return Err(usage(format!("--dtype {other}: use f32, bf16 or f16"))),
    };
    let profile = match &args.profile {
        Some(p) => Profile::load(p).map_err(classify)?,
        None => match Profile::detect(&args.model) {
            Some(p) => p,
            None => {
                tracing::warn!(
                    "no shipped profile matches {}; using {DEFAULT_PROFILE} (pass --profile)",
                    args.model
                );
                Profile::load(DEFAULT_PROFILE).map_err(classify)?
            }
        },
    };
    let dir = resolve_model(&args.model, args.revision.as_deref()).map_err(classify)?;
    let grounder = Grounder::load(&dir, profile, dtype).map_err(classify)?;
    let opts = GroundOptions {
        min_pixels: args.min_pixels,
        max_pixels: args.max_pixels,
        max_new_tokens: args.max_new_tokens,
    };
    let (enc, results) = grounder
        .ground(&bytes, &instructions, &opts)
        .map_err(classify)?;
    if let Some(dir) = &args.dump {
        gta1::grounding::dump::write(dir, &enc, &results[0])
            .map_err(|e| (EXIT_FAILURE, e.to_string()))?;
    }
    if let Some(out) = &args.draw {
        let points: Vec<_> = results
            .iter()
            .filter_map(|r| r.point.map(|p| p.native))
            .collect();
        gta1::grounding::dump::draw(&bytes, &points, out)
            .map_err(|e| (EXIT_FAILURE, e.to_string()))?;
    }
    let json: Vec<serde_json::Value> = results.iter().map(|r| result_json(r, &grounder)).collect();
    if args.json {
        let v = if json.len() == 1 {
            json[0].clone()
        } else {
            serde_json::Value::Array(json)
        };
        println!("{}", serde_json::to_string_pretty(&v).unwrap());
    } else {
        for r in &results {
            let (w, h) = enc.image.resized_size();
            match r.point {
                Some(p) => println!(
                    "({:.0}, {:.0})  {}  [resized {w}x{h}: ({:.0}, {:.0}); {:.0} ms]",
                    p.native.x,
                    p.native.y,
                    r.instruction,
                    p.resized.x,
                    p.resized.y,
                    r.timings.total
                ),
                None => println!("no point  {}  [answer: {:?}]", r.instruction, r.raw),
            }
        }
    }
    Ok(if results.iter().all(|r| r.point.is_some()) {
        0
    } else {
        EXIT_NO_POINT
    })
}

fn result_json(r: &GroundResult, g: &Grounder) -> serde_json::Value {
    serde_json::json!({
        "instruction": r.instruction,
        "x": r.point.map(|p| p.native.x),
        "y": r.point.map(|p| p.native.y),
        "point_resized": r.point.map(|p| serde_json::json!({"x": p.resized.x, "y": p.resized.y})),
        "parsed": r.parsed.map(|p| serde_json::json!({"x": p.x, "y": p.y, "format": format!("{:?}", p.format)})),
        "resized": r.resized,
        "original": r.original,
        "raw": r.raw,
        "profile": g.profile.name,
        "generated_tokens": r.generated_tokens,
        "timings_ms": r.timings,
        "error": if r.point.is_none() { Some("the answer contains no point") } else { None },
    })
}
