//! The `gta1` command line: argument parsing and wiring only.

use clap::{Args, Parser, Subcommand};
use gta1::backend::device::{DeviceChoice, DeviceInfo};
use gta1::backend::int8::Quantize;
use gta1::backend::{configure_threads, BackendKind, DTypeChoice, WeightsChoice};
use gta1::grounding::hub::{resolve_model, DEFAULT_MODEL};
use gta1::grounding::profile::{Profile, DEFAULT_PROFILE};
use gta1::grounding::{GroundOptions, GroundResult, Grounder};
use gta1::model::footprint::human;
use gta1::model::Compute;
use gta1::pipeline::CacheConfig;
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
    /// Run the OpenAI-compatible grounding server.
    Serve(Box<ServeArgs>),
    /// Score a model on ScreenSpot v1/v2/Pro or OSWorld-G.
    Bench(Box<BenchArgs>),
    /// Serve the grounding tools to an MCP host (Claude Code, Cursor, ...) over stdio (docs/mcp.md).
    Mcp(Box<McpArgs>),
}

#[derive(Args)]
struct McpArgs {
    /// Checkpoint directory or Hugging Face hub id.
    #[arg(long, env = "GTA1_MODEL", default_value = DEFAULT_MODEL)]
    model: String,
    /// Hub revision (branch, tag or commit) when --model is a hub id.
    #[arg(long, env = "GTA1_REVISION")]
    revision: Option<String>,
    /// Profile name or path; detected from the model when omitted.
    #[arg(long, env = "GTA1_PROFILE")]
    profile: Option<String>,
    #[command(flatten)]
    compute: ComputeArgs,
    /// Tool calls grounded at once (queued + running); beyond it a call answers "busy".
    #[arg(long, env = "GTA1_MAX_CONCURRENT_REQUESTS", default_value_t = 16, value_parser = within::<1, 65_536>)]
    max_concurrent_requests: usize,
    /// Largest decoded image in pixels, checked from the header before decoding.
    #[arg(long, env = "GTA1_MAX_IMAGE_PIXELS", default_value_t = 100_000_000, value_parser = within_u64::<1, { 1 << 32 }>)]
    max_image_pixels: u64,
    /// Largest screenshot in bytes (a file, URL or data URL).
    #[arg(long, env = "GTA1_MAX_TOTAL_IMAGE_BYTES", default_value_t = 64 * 1024 * 1024, value_parser = within::<1, { 1 << 34 }>)]
    max_total_image_bytes: usize,
    /// Largest `max_pixels` a call may ask for; default: the larger of the profile's max_pixels and
    /// Qwen2.5-VL's 12,845,056.
    #[arg(long, env = "GTA1_MAX_PIXELS_LIMIT", value_parser = pixels)]
    max_pixels_limit: Option<usize>,
    /// Seconds (decimals allowed) one tool call may take, image download included.
    #[arg(long, env = "GTA1_REQUEST_TIMEOUT", default_value_t = 600.0)]
    request_timeout: f64,
    /// Allow http(s) image URLs (private addresses are refused unless --allow-private-image-hosts).
    #[arg(long, env = "GTA1_ALLOW_REMOTE_IMAGES")]
    allow_remote_images: bool,
    /// With --allow-remote-images, also fetch from private, loopback and link-local addresses.
    #[arg(long, env = "GTA1_ALLOW_PRIVATE_IMAGE_HOSTS")]
    allow_private_image_hosts: bool,
    /// Vision encodings of recent screenshots kept for reuse (0 disables).
    #[arg(long, env = "GTA1_IMAGE_CACHE_SIZE", default_value_t = 16, value_parser = within::<0, 65_536>)]
    image_cache_size: usize,
    /// Megabytes of prompt-prefix keys/values kept for reuse (0 disables).
    #[arg(long, env = "GTA1_PREFIX_CACHE_MB", default_value_t = 1024, value_parser = within::<0, { 1 << 22 }>)]
    prefix_cache_mb: usize,
}

#[derive(Args)]
struct BenchArgs {
    /// Dataset file or directory.
    #[arg(long)]
    dataset: PathBuf,
    /// Dataset format (auto: detected from the files).
    #[arg(long, value_enum, default_value_t = FormatChoice::Auto)]
    format: FormatChoice,
    /// Where image paths are resolved from (default: next to the dataset).
    #[arg(long)]
    images: Option<PathBuf>,
    /// Run this checkpoint in process (directory or hub id).
    #[arg(long, conflicts_with = "endpoint")]
    model: Option<String>,
    /// Hub revision (branch, tag or commit) when --model is a hub id.
    #[arg(long)]
    revision: Option<String>,
    /// Profile (prompt, parser, coordinates); detected from --model, gta1-7b for endpoints.
    #[arg(long)]
    profile: Option<String>,
    /// OpenAI-compatible server(s) to send samples to (repeat the flag): every request of one screenshot goes
    /// to one endpoint, chosen by a hash of its bytes, with that hash as its `x-session-id` header.
    #[arg(long)]
    endpoint: Vec<String>,
    /// Sent as `Authorization: Bearer <key>` to the endpoints (GTA1_API_KEY keeps it out of `ps`).
    #[arg(long, env = "GTA1_API_KEY")]
    api_key: Option<String>,
    /// Remote request kind: chat (/v1/chat/completions, any OpenAI server) or ground (gta1's /v1/ground).
    #[arg(long, value_enum, default_value_t = RemoteApiChoice::Chat)]
    remote_api: RemoteApiChoice,
    /// Concurrent requests per endpoint (remote mode).
    #[arg(long, default_value_t = 4, value_parser = within::<1, 1024>)]
    concurrency: usize,
    /// Seconds one try of a remote request may take (decimals allowed); a try that runs out is retried
    /// once, then the sample is an error.
    #[arg(long, default_value_t = 120.0)]
    request_timeout: f64,
    /// Run only the first N samples (after --filter).
    #[arg(long)]
    limit: Option<usize>,
    /// Keep samples whose label matches, e.g. split=web, ui_type=icon, group=CAD, category=refusal.
    #[arg(long = "filter")]
    filters: Vec<String>,
    /// Pixel budget of the resized screenshots (also sent to endpoints as the max_pixels extension);
    /// default: the profile's.
    #[arg(long, value_parser = pixels)]
    max_pixels: Option<usize>,
    #[command(flatten)]
    compute: ComputeArgs,
    /// Folder for results.jsonl, report.json, report.md, report.html, run.json and gallery/.
    #[arg(long)]
    out: PathBuf,
    /// Skip samples already in OUT/results.jsonl.
    #[arg(long)]
    resume: bool,
    /// Draw the misses into OUT/gallery (shown in report.html).
    #[arg(long)]
    gallery: bool,
    /// Draw every sample into OUT/gallery, and show them all in report.html.
    #[arg(long)]
    gallery_all: bool,
    /// Zoom-in refinement with D steps (with --model, or gta1 endpoints and --remote-api ground): the report
    /// gives every depth from 0 to D beside each other, accuracy and mean time per sample, from the one run
    /// (docs/zoom.md).
    #[arg(long, value_name = "D", value_parser = within::<0, 8>)]
    zoom: Option<usize>,
    /// With --zoom: stop a sample's walk as soon as a step's confidence reaches this (0 to 1).
    #[arg(long, value_name = "C", requires = "zoom", value_parser = unit_interval)]
    zoom_below_confidence: Option<f64>,
    /// With --zoom: ZoomClick's pre-zoom, four more calls at step 0 on the screenshot's quarters.
    #[arg(long, requires = "zoom")]
    zoom_prezoom: bool,
}

/// `--cache-scope` of `gta1 serve`.
#[derive(Clone, Copy, clap::ValueEnum)]
enum CacheScopeChoice {
    Session,
    Shared,
}

#[derive(Args)]
struct ServeArgs {
    /// Checkpoint directory or Hugging Face hub id.
    #[arg(long, env = "GTA1_MODEL", default_value = DEFAULT_MODEL)]
    model: String,
    /// Hub revision (branch, tag or commit) when --model is a hub id.
    #[arg(long, env = "GTA1_REVISION")]
    revision: Option<String>,
    /// Profile name or path; detected from the model when omitted.
    #[arg(long, env = "GTA1_PROFILE")]
    profile: Option<String>,
    /// Name reported by /v1/models (any name is accepted in requests).
    #[arg(long, env = "GTA1_SERVED_MODEL_NAME")]
    served_model_name: Option<String>,
    #[command(flatten)]
    compute: ComputeArgs,
    /// Address to listen on: loopback by default, so only this machine can reach the model; `0.0.0.0` (or a
    /// LAN address) to serve the network, best with --api-key.
    #[arg(long, env = "GTA1_HOST", default_value = "127.0.0.1")]
    host: String,
    /// Port to listen on.
    #[arg(long, env = "GTA1_PORT", default_value_t = 8000)]
    port: u16,
    /// Require `Authorization: Bearer <key>` on the API endpoints and /metrics (GTA1_API_KEY keeps it out
    /// of `ps`). Repeat it, or comma-separate in GTA1_API_KEY, for several tenants: each key has caches of
    /// its own.
    #[arg(long = "api-key", env = "GTA1_API_KEY", value_delimiter = ',')]
    api_keys: Vec<String>,
    /// Who shares cached screenshots and prompt prefixes within one API key and cache_salt: `session`
    /// (requests with the same x-session-id; a request without one reuses only its own work) or `shared`
    /// (every request, for a single-user machine).
    #[arg(long, env = "GTA1_CACHE_SCOPE", value_enum, default_value_t = CacheScopeChoice::Session)]
    cache_scope: CacheScopeChoice,
    /// A `Host` name this server answers to besides IP addresses and localhost (repeat it, or
    /// comma-separate; `.example.com` for a domain and its subdomains; `*` for any): the guard against
    /// DNS rebinding.
    #[arg(
        long = "allowed-host",
        env = "GTA1_ALLOWED_HOSTS",
        value_delimiter = ','
    )]
    allowed_hosts: Vec<String>,
    /// Serve /metrics without the API key (for a scraper that cannot send one).
    #[arg(long, env = "GTA1_PUBLIC_METRICS")]
    public_metrics: bool,
    /// Let the MCP tools on /mcp capture this machine's screen (`screen: true`) for any caller that passes
    /// the key; off by default, since an HTTP caller's screen is not this machine's.
    #[arg(long, env = "GTA1_ALLOW_SCREEN_CAPTURE")]
    allow_screen_capture: bool,
    /// Requests admitted at once (queued + running); beyond it the server answers 429.
    #[arg(long, env = "GTA1_MAX_CONCURRENT_REQUESTS", default_value_t = 16, value_parser = within::<1, 65_536>)]
    max_concurrent_requests: usize,
    /// Largest request body in bytes (413 beyond).
    #[arg(long, env = "GTA1_MAX_BODY_BYTES", default_value_t = 32 * 1024 * 1024, value_parser = within::<1024, { 1 << 32 }>)]
    max_body_bytes: usize,
    /// Largest decoded image in pixels, checked from the header before decoding.
    #[arg(long, env = "GTA1_MAX_IMAGE_PIXELS", default_value_t = 100_000_000, value_parser = within_u64::<1, { 1 << 32 }>)]
    max_image_pixels: u64,
    /// max_tokens of a request that gives none.
    #[arg(long, env = "GTA1_DEFAULT_MAX_TOKENS", default_value_t = 100, value_parser = within::<1, { 1 << 24 }>)]
    default_max_tokens: usize,
    /// Optional cap on max_tokens; by default any value that fits the context is accepted, as vLLM does.
    #[arg(long, env = "GTA1_MAX_NEW_TOKENS_LIMIT", value_parser = within::<1, { 1 << 24 }>)]
    max_new_tokens_limit: Option<usize>,
    /// Seconds (decimals allowed) from admission to the answer, image downloads included; then 504 and the
    /// job is cancelled.
    #[arg(long, env = "GTA1_REQUEST_TIMEOUT", default_value_t = 600.0)]
    request_timeout: f64,
    /// Seconds to keep serving after SIGTERM while /health answers 503 (decimals allowed; 0 = stop
    /// accepting at once): the time a gateway or endpoint picker needs to stop sending. In-flight requests
    /// then get --request-timeout to finish.
    #[arg(long, env = "GTA1_DRAIN_DELAY", default_value_t = 0.0)]
    drain_delay: f64,
    /// Seconds a client has to send a request's line and headers; also the longest an idle keep-alive
    /// connection stays open.
    #[arg(long, env = "GTA1_HEADER_READ_TIMEOUT", default_value_t = 30.0)]
    header_read_timeout: f64,
    /// Seconds a client has to send the whole request body (408 after).
    #[arg(long, env = "GTA1_BODY_READ_TIMEOUT", default_value_t = 60.0)]
    body_read_timeout: f64,
    /// Seconds a response may wait for the client to read it; then the connection is closed and its request
    /// cancelled (a stream that is never read cannot hold the server).
    #[arg(long, env = "GTA1_WRITE_TIMEOUT", default_value_t = 30.0)]
    write_timeout: f64,
    /// Connections open at once; more wait in the listen backlog.
    #[arg(long, env = "GTA1_MAX_CONNECTIONS", default_value_t = 1024, value_parser = within::<1, { 1 << 20 }>)]
    max_connections: usize,
    /// Images in one request (400 beyond), checked before any is fetched.
    #[arg(long, env = "GTA1_MAX_IMAGES_PER_REQUEST", default_value_t = 8, value_parser = within::<1, 1024>)]
    max_images_per_request: usize,
    /// Bytes of all images of one request together (400 beyond).
    #[arg(long, env = "GTA1_MAX_TOTAL_IMAGE_BYTES", default_value_t = 64 * 1024 * 1024, value_parser = within::<1, { 1 << 34 }>)]
    max_total_image_bytes: usize,
    /// Largest `max_pixels` a request may ask for (400 beyond); default: the larger of the profile's
    /// max_pixels and Qwen2.5-VL's 12,845,056.
    #[arg(long, env = "GTA1_MAX_PIXELS_LIMIT", value_parser = pixels)]
    max_pixels_limit: Option<usize>,
    /// Allow http(s) image URLs (private addresses are refused unless --allow-private-image-hosts).
    #[arg(long, env = "GTA1_ALLOW_REMOTE_IMAGES")]
    allow_remote_images: bool,
    /// With --allow-remote-images, also fetch from private, loopback and link-local addresses (an intranet
    /// image host). Any client can then make the server request internal URLs.
    #[arg(long, env = "GTA1_ALLOW_PRIVATE_IMAGE_HOSTS")]
    allow_private_image_hosts: bool,
    /// Allow local image paths under this directory.
    #[arg(long, env = "GTA1_ALLOWED_LOCAL_MEDIA_PATH")]
    allowed_local_media_path: Option<PathBuf>,
    /// Vision encodings of recent screenshots kept for reuse (0 disables).
    #[arg(long, env = "GTA1_IMAGE_CACHE_SIZE", default_value_t = 16, value_parser = within::<0, 65_536>)]
    image_cache_size: usize,
    /// Megabytes of prompt-prefix keys/values kept for reuse (0 disables): a repeated system prompt +
    /// screenshot only runs its new tokens.
    #[arg(long, env = "GTA1_PREFIX_CACHE_MB", default_value_t = 1024, value_parser = within::<0, { 1 << 22 }>)]
    prefix_cache_mb: usize,
    /// Log as JSON lines.
    #[arg(long, env = "GTA1_LOG_JSON")]
    log_json: bool,
    /// Do not serve the playground page at `/` (also GTA1_UI=0).
    #[arg(long)]
    no_ui: bool,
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
    #[arg(long, required_unless_present = "screen", conflicts_with = "screen")]
    image: Option<String>,
    /// Capture the screen (the X11 display DISPLAY names) instead of --image; the point is in its pixels.
    #[arg(long)]
    screen: bool,
    /// Profile name (see `gta1 models`) or path to a profile .toml; detected from the model when omitted.
    #[arg(long, env = "GTA1_PROFILE")]
    profile: Option<String>,
    /// Pixel budget of the resized screenshot (the model sees at most this many pixels); default: the
    /// profile's.
    #[arg(long, value_parser = pixels)]
    max_pixels: Option<usize>,
    /// Smallest pixel budget (smaller screenshots are scaled up to it); default: the profile's.
    #[arg(long, value_parser = pixels)]
    min_pixels: Option<usize>,
    /// Most tokens the model may write per answer; default: the profile's.
    #[arg(long, value_parser = within::<1, { 1 << 24 }>)]
    max_new_tokens: Option<usize>,
    /// Zoom-in refinement: after the whole screenshot, ground again on D successively smaller crops around
    /// the point (ZoomClick's windows: half the view, at least 768 px; docs/zoom.md).
    #[arg(long, value_name = "D", value_parser = within::<0, 8>)]
    zoom: Option<usize>,
    /// With --zoom: stop as soon as a step's confidence reaches this (0 to 1).
    #[arg(long, value_name = "C", requires = "zoom", value_parser = unit_interval)]
    zoom_below_confidence: Option<f64>,
    /// With --zoom: ZoomClick's pre-zoom, four more calls at step 0 on the screenshot's quarters.
    #[arg(long, requires = "zoom")]
    zoom_prezoom: bool,
    #[command(flatten)]
    compute: ComputeArgs,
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

/// `--format` of `gta1 bench`.
#[derive(Clone, Copy, clap::ValueEnum)]
enum FormatChoice {
    Auto,
    Screenspot,
    #[value(name = "screenspot-v2")]
    ScreenspotV2,
    ScreenspotPro,
    OsworldG,
}

/// `--remote-api` of `gta1 bench`.
#[derive(Clone, Copy, clap::ValueEnum)]
enum RemoteApiChoice {
    Chat,
    Ground,
}

/// How the model computes; shared by `ground`, `serve` and `bench`.
#[derive(Args)]
struct ComputeArgs {
    /// Matrix-product backend: auto (oneDNN when its library loads, else candle), onednn or candle.
    #[arg(long, env = "GTA1_BACKEND", value_enum, default_value_t = BackendKind::Auto)]
    backend: BackendKind,
    /// Compute dtype: auto (bf16 on oneDNN with native bf16, i.e. AMX or AVX-512 BF16; else f32), bf16, f32, f16.
    #[arg(long, env = "GTA1_DTYPE", value_enum, default_value_t = DTypeChoice::Auto)]
    dtype: DTypeChoice,
    /// Dtype the weights are kept in: auto (a bf16/f16 checkpoint stays as stored when the products are
    /// f32, widened at each product; else the compute dtype; checked against the memory available), bf16,
    /// f16, f32.
    #[arg(long, env = "GTA1_WEIGHTS_DTYPE", value_enum, default_value_t = WeightsChoice::Auto)]
    weights_dtype: WeightsChoice,
    /// Product weights as int8 with a scale per output channel (CPU only): none (default) or int8 (about half
    /// the memory of bf16; integer products on oneDNN). Accuracy on a real checkpoint: measure it with
    /// `gta1 bench`.
    #[arg(long, env = "GTA1_QUANTIZE", value_enum, default_value_t = Quantize::None)]
    quantize: Quantize,
    /// Worker threads for the products and element-wise ops (default: the cores available).
    #[arg(long, env = "GTA1_THREADS", value_parser = within::<1, 4096>)]
    threads: Option<usize>,
    /// Device: auto (the first CUDA GPU when this build has CUDA and the driver shows one, else the CPU), cpu,
    /// cuda or cuda:N.
    #[arg(long, env = "GTA1_DEVICE", default_value = "auto")]
    device: String,
}

impl ComputeArgs {
    /// Sets the thread pools, opens the device, loads the backend and picks the dtype; logs what was chosen.
    fn resolve(&self) -> CliResult<Compute> {
        let device: DeviceChoice = self.device.parse().map_err(usage)?;
        let threads = configure_threads(self.threads);
        let compute = Compute::resolve(device, self.backend, self.dtype, self.weights_dtype)
            .and_then(|c| c.with_quantize(self.quantize))
            .map_err(usage)?;
        let info = DeviceInfo::of(&compute.device);
        tracing::info!(
            device = %info.device,
            gpu = info.name.as_deref().unwrap_or("-"),
            gpu_memory_free = %info.memory_free.map_or("-".into(), human),
            gpu_memory_total = %info.memory_total.map_or("-".into(), human),
            backend = %compute.backend.describe_on(&compute.device),
            dtype = ?compute.dtype,
            quantize = compute.quantize.name(),
            threads,
            "compute"
        );
        Ok(compute)
    }
}

/// Exit statuses documented in the README.
const EXIT_NO_POINT: u8 = 3;
const EXIT_USAGE: u8 = 2;
const EXIT_FAILURE: u8 = 1;

fn init_logs(json: bool, default: &str) {
    let filter =
        tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| default.into());
    // Colours only on a terminal: logs written to files and pipes stay plain text.
    let b = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_writer(std::io::stderr);
    if json {
        b.json().init();
    } else {
        b.init();
    }
}

fn main() -> ExitCode {
    gta1::memory::one_heap_for_all_threads();
    let cli = Cli::parse();
    match &cli.command {
        Command::Serve(a) => init_logs(a.log_json, "info"),
        // The hub's progress lines too: without a terminal they are all a long download shows.
        _ => init_logs(false, "warn,gta1::grounding::hub=info"),
    }
    match cli.command {
        Command::Bench(args) => match bench(*args) {
            Ok(()) => ExitCode::SUCCESS,
            Err((code, msg)) => {
                eprintln!("error: {msg}");
                ExitCode::from(code)
            }
        },
        Command::Serve(args) => match serve(*args) {
            Ok(()) => ExitCode::SUCCESS,
            Err((code, msg)) => {
                eprintln!("error: {msg}");
                ExitCode::from(code)
            }
        },
        Command::Mcp(args) => match mcp(*args) {
            Ok(()) => ExitCode::SUCCESS,
            Err((code, msg)) => {
                eprintln!("error: {msg}");
                ExitCode::from(code)
            }
        },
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

/// Exit code by cause: the user's input or setup (bad image, missing file, unknown profile, a checkpoint that
/// is not one) is 2, a failure of the program is 1.
fn classify(e: gta1::Error) -> (u8, String) {
    use gta1::error::Cause;
    let code = match (&e, e.cause()) {
        (gta1::Error::Candle(_) | gta1::Error::Internal(_), _) => EXIT_FAILURE,
        (_, Cause::Input | Cause::Server | Cause::Cancelled) => EXIT_USAGE,
    };
    (code, e.to_string())
}

fn pick_profile(profile: Option<&str>, model: &str) -> CliResult<Profile> {
    match profile {
        Some(p) => Profile::load(p).map_err(classify),
        None => {
            match Profile::detect(model) {
                Some(p) => Ok(p),
                None => {
                    tracing::warn!("no shipped profile matches {model}; using {DEFAULT_PROFILE} (pass --profile)");
                    Profile::load(DEFAULT_PROFILE).map_err(classify)
                }
            }
        }
    }
}

fn bench(a: BenchArgs) -> CliResult<()> {
    use gta1::bench::{dataset, run, BenchOptions, Predictor, RemoteApi};
    let format = match a.format {
        FormatChoice::Auto => None,
        FormatChoice::Screenspot => Some(dataset::Format::Screenspot),
        FormatChoice::ScreenspotV2 => Some(dataset::Format::ScreenspotV2),
        FormatChoice::ScreenspotPro => Some(dataset::Format::ScreenspotPro),
        FormatChoice::OsworldG => Some(dataset::Format::OsworldG),
    };
    let filters = a
        .filters
        .iter()
        .map(|f| {
            f.split_once('=')
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .ok_or_else(|| usage(format!("--filter {f}: use KEY=VALUE, e.g. split=web")))
        })
        .collect::<CliResult<Vec<_>>>()?;
    if a.zoom.is_some() && a.model.is_none() && !matches!(a.remote_api, RemoteApiChoice::Ground) {
        return Err(usage(
            "--zoom runs in process (--model) or against gta1 endpoints with --remote-api ground (chat \
             completions have no zoom)",
        ));
    }
    let ds = dataset::load(&a.dataset, format, a.images.as_deref()).map_err(classify)?;
    let opts = BenchOptions {
        limit: a.limit,
        filters,
        max_pixels: a.max_pixels,
        resume: a.resume,
        gallery: a.gallery,
        gallery_all: a.gallery_all,
        out: a.out.clone(),
        progress_every: std::time::Duration::from_secs(10),
        zoom: a.zoom.map(|depth| gta1::grounding::zoom::ZoomOptions {
            depth,
            below_confidence: a.zoom_below_confidence,
            prezoom: a.zoom_prezoom,
            ..Default::default()
        }),
    };
    let started = std::time::Instant::now();
    let report = if let Some(model) = &a.model {
        let profile = pick_profile(a.profile.as_deref(), model)?;
        let dir = resolve_model(model, a.revision.as_deref()).map_err(classify)?;
        let g = Grounder::load(
            &dir,
            profile.clone(),
            &a.compute.resolve()?,
            CacheConfig::default(),
        )
        .map_err(classify)?;
        let engine = gta1::engine::Engine::start(g, 1, model);
        run(
            &ds,
            Predictor::Local {
                engine: &engine,
                profile: Box::new(profile),
            },
            &opts,
        )
        .map_err(classify)?
    } else if !a.endpoint.is_empty() {
        let profile =
            Profile::load(a.profile.as_deref().unwrap_or(DEFAULT_PROFILE)).map_err(classify)?;
        let api = match a.remote_api {
            RemoteApiChoice::Chat => RemoteApi::Chat,
            RemoteApiChoice::Ground => RemoteApi::Ground,
        };
        let backend = Predictor::Remote(Box::new(gta1::bench::Remote {
            endpoints: a.endpoint.clone(),
            api_key: a.api_key.clone(),
            profile,
            concurrency: a.concurrency,
            api,
            request_timeout: seconds("--request-timeout", a.request_timeout)?,
        }));
        run(&ds, backend, &opts).map_err(classify)?
    } else {
        return Err(usage(
            "give --model (run in process) or --endpoint URL (an OpenAI-compatible server)",
        ));
    };
    let o = &report.overall;
    eprintln!(
        "bench: {} samples in {:.1} s: {} correct ({:.1}%), {} wrong format, {} errors; report in {}",
        o.total,
        started.elapsed().as_secs_f64(),
        o.correct,
        o.accuracy,
        o.wrong_format,
        o.errors,
        a.out.join("report.md").display()
    );
    print!("{}", gta1::bench::report::markdown(&report));
    Ok(())
}

fn serve(args: ServeArgs) -> CliResult<()> {
    use gta1::server::listen::{ConnectionLimits, Drain, Listening, ServeError};
    use gta1::server::{media::MediaPolicy, ServerConfig};
    let compute = args.compute.resolve()?;
    let profile = pick_profile(args.profile.as_deref(), &args.model)?;
    // The name the server is bound to is one it answers to.
    let mut hosts = args.allowed_hosts.clone();
    if args.host.parse::<std::net::IpAddr>().is_err() {
        hosts.push(args.host.clone());
    }
    let allowed_hosts = gta1::server::guard::HostPolicy::from_flags(&hosts).map_err(usage)?;
    if args.max_concurrent_requests == 0 {
        return Err(usage("--max-concurrent-requests must be at least 1"));
    }
    // Bound before the model loads: a port in use fails at once, not after minutes of loading.
    let addr = format!("{}:{}", args.host, args.port);
    let listening =
        Listening::bind(&addr).map_err(|e| usage(format!("cannot listen on {addr}: {e}")))?;
    let caches = CacheConfig {
        image_entries: args.image_cache_size,
        prefix_bytes: args.prefix_cache_mb.saturating_mul(1 << 20),
    };
    let max_pixels_limit = args
        .max_pixels_limit
        .unwrap_or_else(|| default_max_pixels_limit(&profile));
    let request_timeout = seconds("--request-timeout", args.request_timeout)?;
    let drain_delay = std::time::Duration::try_from_secs_f64(args.drain_delay)
        .ok()
        .filter(|d| d.as_secs() <= 3600)
        .ok_or_else(|| {
            usage(format!(
                "--drain-delay must be 0 to 3600 seconds, got {}",
                args.drain_delay
            ))
        })?;
    let api_keys: Vec<String> = args
        .api_keys
        .iter()
        .map(|k| k.trim().to_string())
        .filter(|k| !k.is_empty())
        .collect();
    if !args.api_keys.is_empty() && api_keys.is_empty() {
        return Err(usage(
            "--api-key (GTA1_API_KEY) is empty: give a key, or leave it unset for no authentication",
        ));
    }
    let loopback = match args.host.parse::<std::net::IpAddr>() {
        Ok(ip) => ip.is_loopback(),
        Err(_) => args.host.eq_ignore_ascii_case("localhost"),
    };
    if !loopback && api_keys.is_empty() {
        tracing::warn!(
            host = %args.host,
            "listening beyond this machine without an API key: anyone who can reach port {} can use the \
             model; set --api-key (GTA1_API_KEY) or listen on 127.0.0.1",
            args.port
        );
    }
    let cfg = ServerConfig {
        api_keys,
        cache_scope: match args.cache_scope {
            CacheScopeChoice::Session => gta1::server::CacheScope::Session,
            CacheScopeChoice::Shared => gta1::server::CacheScope::Shared,
        },
        max_body_bytes: args.max_body_bytes,
        max_new_tokens_limit: args.max_new_tokens_limit,
        default_max_tokens: args
            .default_max_tokens
            .min(args.max_new_tokens_limit.unwrap_or(usize::MAX)),
        request_timeout,
        body_read_timeout: seconds("--body-read-timeout", args.body_read_timeout)?,
        max_images_per_request: args.max_images_per_request,
        max_total_image_bytes: args.max_total_image_bytes,
        max_pixels_limit,
        ui: !args.no_ui && ui_from_env()?,
        allowed_hosts,
        public_metrics: args.public_metrics,
        allow_screen_capture: args.allow_screen_capture,
        media: MediaPolicy {
            allow_remote: args.allow_remote_images,
            allow_private_hosts: args.allow_private_image_hosts,
            allowed_local_dir: args.allowed_local_media_path.clone(),
            max_bytes: args.max_body_bytes,
            fetch_timeout: std::time::Duration::from_secs(30),
        },
    };
    let limits = ConnectionLimits {
        max_connections: args.max_connections.max(1),
        header_read_timeout: seconds("--header-read-timeout", args.header_read_timeout)?,
        write_timeout: seconds("--write-timeout", args.write_timeout)?,
    };
    let drain = Drain {
        delay: drain_delay,
        finish: request_timeout,
    };
    // /v1/models shows a local checkpoint by its directory's name, not its path on this machine.
    let name = args.served_model_name.clone().unwrap_or_else(|| {
        let p = std::path::Path::new(&args.model);
        match (p.is_dir(), p.file_name()) {
            (true, Some(n)) => n.to_string_lossy().into_owned(),
            _ => args.model.clone(),
        }
    });
    // Downloading and loading run while the listener answers `/live` (and 503 elsewhere).
    let load = || {
        let limits = EngineLimits {
            caches,
            max_image_pixels: args.max_image_pixels,
            max_concurrent: args.max_concurrent_requests,
        };
        load_engine(
            &args.model,
            args.revision.as_deref(),
            profile,
            &compute,
            limits,
            &name,
        )
    };
    listening
        .serve(std::sync::Arc::new(cfg), limits, drain, load)
        .map_err(|e| match e {
            ServeError::Load(e) => e,
            ServeError::Io(e) => (EXIT_FAILURE, e.to_string()),
        })?;
    tracing::info!("shut down cleanly");
    Ok(())
}

/// `gta1 mcp`: the MCP tools on stdio. The protocol owns stdout; every log line goes to stderr. The
/// handshake is answered at once and the model loads beside it (a host gives a server seconds to start);
/// tool calls wait for the load, or answer why it failed.
fn mcp(args: McpArgs) -> CliResult<()> {
    use gta1::server::mcp::{GroundTools, Transport};
    use gta1::server::{media::MediaPolicy, AppState, CacheScope, Lifecycle, ServerConfig};
    use rmcp::ServiceExt;
    let compute = args.compute.resolve()?;
    let profile = pick_profile(args.profile.as_deref(), &args.model)?;
    let max_pixels_limit = args
        .max_pixels_limit
        .unwrap_or_else(|| default_max_pixels_limit(&profile));
    let cfg = ServerConfig {
        api_keys: vec![],
        cache_scope: CacheScope::Shared,
        max_body_bytes: args.max_total_image_bytes,
        max_new_tokens_limit: None,
        default_max_tokens: 100,
        request_timeout: seconds("--request-timeout", args.request_timeout)?,
        body_read_timeout: std::time::Duration::from_secs(60),
        max_images_per_request: 1,
        max_total_image_bytes: args.max_total_image_bytes,
        max_pixels_limit,
        media: MediaPolicy {
            allow_remote: args.allow_remote_images,
            allow_private_hosts: args.allow_private_image_hosts,
            allowed_local_dir: None,
            max_bytes: args.max_total_image_bytes,
            fetch_timeout: std::time::Duration::from_secs(30),
        },
        ui: false,
        allowed_hosts: gta1::server::guard::HostPolicy::from_flags(&[]).map_err(usage)?,
        public_metrics: false,
        allow_screen_capture: true,
    };
    let caches = CacheConfig {
        image_entries: args.image_cache_size,
        prefix_bytes: args.prefix_cache_mb.saturating_mul(1 << 20),
    };
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| (EXIT_FAILURE, e.to_string()))?;
    let (loaded, loading) = tokio::sync::watch::channel(None);
    let server = runtime.spawn(async move {
        let service = GroundTools::loading(loading, Transport::Stdio)
            .serve(rmcp::transport::stdio())
            .await
            .map_err(|e| (EXIT_FAILURE, format!("MCP handshake on stdio failed: {e}")))?;
        service
            .waiting()
            .await
            .map_err(|e| (EXIT_FAILURE, format!("MCP server stopped: {e}")))?;
        Ok::<(), (u8, String)>(())
    });
    // Loaded on this thread, which lives as long as the process: the prompt sandbox's child process follows
    // the thread that forked it.
    let limits = EngineLimits {
        caches,
        max_image_pixels: args.max_image_pixels,
        max_concurrent: args.max_concurrent_requests,
    };
    let state = load_engine(
        &args.model,
        args.revision.as_deref(),
        profile,
        &compute,
        limits,
        &args.model,
    )
    .map(|engine| AppState {
        engine,
        cfg: std::sync::Arc::new(cfg),
        life: std::sync::Arc::new(Lifecycle::default()),
    })
    .map_err(|(_, msg)| {
        tracing::error!("the model did not load: {msg}");
        format!(
            "the model did not load: {msg}; fix the gta1 mcp command in the host's configuration"
        )
    });
    if state.is_ok() {
        tracing::info!("model loaded; tools ready");
    }
    let _ = loaded.send(Some(state));
    runtime
        .block_on(server)
        .map_err(|e| (EXIT_FAILURE, format!("MCP server failed: {e}")))??;
    runtime.shutdown_timeout(std::time::Duration::from_secs(5));
    Ok(())
}

/// `--max-pixels-limit`'s default: the larger of the profile's budget and Qwen2.5-VL's own default (16,384
/// visual tokens), so clients written for it are not refused.
fn default_max_pixels_limit(profile: &Profile) -> usize {
    profile.max_pixels.max(12_845_056)
}

/// What `serve` and `mcp` give the engine beside the model.
struct EngineLimits {
    caches: CacheConfig,
    max_image_pixels: u64,
    max_concurrent: usize,
}

/// Downloads (when a hub id) and loads the model, then starts the engine that `serve` and `mcp` answer with.
fn load_engine(
    model: &str,
    revision: Option<&str>,
    profile: Profile,
    compute: &Compute,
    limits: EngineLimits,
    name: &str,
) -> CliResult<gta1::engine::Engine> {
    let dir = resolve_model(model, revision).map_err(classify)?;
    tracing::info!(model = %dir.display(), profile = %profile.name, "loading");
    let mut grounder = Grounder::load(&dir, profile, compute, limits.caches).map_err(classify)?;
    grounder.pipeline.processor.max_decoded_pixels = limits.max_image_pixels;
    Ok(gta1::engine::Engine::start(
        grounder,
        limits.max_concurrent,
        name,
    ))
}

/// `GTA1_UI`: on unless 0/false/off/no.
fn ui_from_env() -> CliResult<bool> {
    match std::env::var("GTA1_UI")
        .ok()
        .as_deref()
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        None | Some("1" | "true" | "on" | "yes" | "") => Ok(true),
        Some("0" | "false" | "off" | "no") => Ok(false),
        Some(other) => Err(usage(format!(
            "GTA1_UI={other:?}: expected 1/true/on or 0/false/off"
        ))),
    }
}

/// A positive number of seconds (decimals allowed) from a flag, at most a week.
fn seconds(flag: &str, v: f64) -> CliResult<std::time::Duration> {
    std::time::Duration::try_from_secs_f64(v)
        .ok()
        .filter(|d| !d.is_zero() && d.as_secs() <= 7 * 24 * 3600)
        .ok_or_else(|| {
            usage(format!(
                "{flag} must be a positive number of seconds, at most 604800 (a week), got {v}"
            ))
        })
}

/// A whole number in `LO..=HI` for a count or size flag (clap names the flag and exits 2 otherwise): the
/// bounds keep the allocations and the arithmetic sized from flags far from overflow.
fn within<const LO: u64, const HI: u64>(s: &str) -> Result<usize, String> {
    within_u64::<LO, HI>(s).map(|v| v as usize)
}

fn within_u64<const LO: u64, const HI: u64>(s: &str) -> Result<u64, String> {
    let v: u64 = s
        .trim()
        .parse()
        .map_err(|_| format!("{s:?} is not a whole number (expected {LO} to {HI})"))?;
    if !(LO..=HI).contains(&v) {
        return Err(format!("{v} is out of range: expected {LO} to {HI}"));
    }
    Ok(v)
}

/// A number from 0 to 1 (`--zoom-below-confidence`).
fn unit_interval(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("{s:?} is not a number (expected 0 to 1)"))?;
    if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
        return Err(format!("{v} is out of range: expected 0 to 1"));
    }
    Ok(v)
}

/// A pixel count (`--max-pixels`, `--min-pixels`, `--max-pixels-limit`).
fn pixels(s: &str) -> Result<usize, String> {
    within::<1, { gta1::model::config::bounds::PIXELS as u64 }>(s)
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
    let bytes = match args.image.as_deref() {
        None => gta1::screen::capture().map_err(usage)?.png,
        Some("-") => {
            let mut b = Vec::new();
            std::io::stdin()
                .read_to_end(&mut b)
                .map_err(|e| usage(format!("cannot read the image from stdin: {e}")))?;
            b
        }
        Some(path) => {
            std::fs::read(path).map_err(|e| usage(format!("cannot read image {path}: {e}")))?
        }
    };
    let compute = args.compute.resolve()?;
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
    // The memory check sizes the working set for the largest image this call may use.
    let mut profile = profile;
    if let Some(p) = args.max_pixels {
        profile.max_pixels = p;
    }
    let grounder =
        Grounder::load(&dir, profile, &compute, CacheConfig::default()).map_err(classify)?;
    let opts = GroundOptions {
        min_pixels: args.min_pixels,
        max_pixels: args.max_pixels,
        max_new_tokens: args.max_new_tokens,
        zoom: args.zoom.map(|depth| gta1::grounding::zoom::ZoomOptions {
            depth,
            below_confidence: args.zoom_below_confidence,
            prezoom: args.zoom_prezoom,
            ..Default::default()
        }),
        ..Default::default()
    };
    let (image, results) = grounder
        .ground(&bytes, &instructions, &opts)
        .map_err(classify)?;
    if let Some(dir) = &args.dump {
        let r = &results[0];
        gta1::pipeline::dump::write(
            dir,
            &grounder.pipeline,
            &bytes,
            &image,
            &r.prompt_text,
            &r.input_ids,
        )
        .map_err(|e| (EXIT_FAILURE, e.to_string()))?;
    }
    if let Some(out) = &args.draw {
        let points: Vec<_> = results
            .iter()
            .filter_map(|r| r.point.map(|p| p.native))
            .collect();
        gta1::grounding::draw::draw(&bytes, &points, out)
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
            let (w, h) = (image.resized.width, image.resized.height);
            match r.point {
                Some(p) => println!(
                    "({:.0}, {:.0})  {}  [resized {w}x{h}: ({:.0}, {:.0}); {:.0} ms{}]",
                    p.native.x,
                    p.native.y,
                    r.instruction,
                    p.resized.x,
                    p.resized.y,
                    r.timings.total,
                    r.zoom
                        .as_ref()
                        .map(|z| format!("; zoom: {} calls, {}", z.steps.len(), z.stopped))
                        .unwrap_or_default()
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
        "prompt_tokens": r.input_ids.len(),
        "generated_tokens": r.generated_tokens,
        "confidence": r.confidence,
        "timings_ms": r.timings,
        "error": if r.point.is_none() { Some("the answer contains no point") } else { None },
        "zoom": r.zoom,
    })
}
