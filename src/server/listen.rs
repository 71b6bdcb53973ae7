//! Binding, accepting and shutting down, with the limits `axum::serve` leaves open: a cap on open connections, a deadline
//! for each request's headers, and a write timeout that closes a connection whose client stopped reading.
//!
//! hyper starts the header clock when it starts waiting for a request, the next request on a keep-alive
//! connection included, so the same deadline closes idle keep-alive connections and slowloris clients alike.
//! Reading the body has its own deadline (`ServerConfig::body_read_timeout`, enforced in the router).

use crate::engine::Engine;
use axum::Router;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::server::graceful::GracefulShutdown;
use hyper_util::service::TowerToHyperService;
use std::future::Future;
use std::sync::{Arc, OnceLock};
use std::time::Duration;
use tokio::net::TcpListener;
use tokio::sync::Semaphore;
use tokio_io_timeout::TimeoutStream;

/// Per-connection limits of `gta1 serve`.
#[derive(Debug, Clone)]
pub struct ConnectionLimits {
    /// Connections open at once; more wait in the listen backlog until one closes.
    pub max_connections: usize,
    /// Time to send a request's line and headers, and the longest a keep-alive connection may sit idle.
    pub header_read_timeout: Duration,
    /// The longest a response write may wait for the client to read; then the connection is closed (and a
    /// request still running for it is cancelled).
    pub write_timeout: Duration,
}

/// Bytes a connection may have written but not yet sent before a write waits (Linux `TCP_NOTSENT_LOWAT`).
/// Without it the kernel grows a socket's send buffer to megabytes for a client that does not read, so a
/// stalled stream would never make a write wait and the write timeout would not fire.
const UNSENT_BYTES: libc::c_int = 256 * 1024;

#[cfg(target_os = "linux")]
fn limit_unsent_bytes(tcp: &tokio::net::TcpStream) {
    use std::os::fd::AsRawFd;
    // SAFETY: a plain setsockopt on a socket this function borrows, with a pointer to a local int.
    let rc = unsafe {
        libc::setsockopt(
            tcp.as_raw_fd(),
            libc::IPPROTO_TCP,
            libc::TCP_NOTSENT_LOWAT,
            (&UNSENT_BYTES as *const libc::c_int).cast(),
            std::mem::size_of::<libc::c_int>() as libc::socklen_t,
        )
    };
    if rc != 0 {
        tracing::debug!(
            "TCP_NOTSENT_LOWAT not set: {}",
            std::io::Error::last_os_error()
        );
    }
}

#[cfg(not(target_os = "linux"))]
fn limit_unsent_bytes(_: &tokio::net::TcpStream) {}

/// A bound listener and the runtime that will serve it. Binding comes first so that a port in use fails
/// before the model loads.
pub struct Listening {
    runtime: tokio::runtime::Runtime,
    listener: TcpListener,
}

/// How `gta1 serve` stops on SIGTERM (or SIGINT), the way Kubernetes and gateways expect: `/health` turns
/// 503 at once and every response says `Connection: close`; requests are still served for `delay` (the time
/// a gateway or endpoint picker needs to see the 503 and stop sending); then the listener closes and the
/// requests in flight get `finish` to end (`--request-timeout`) before the process exits.
#[derive(Debug, Clone, Copy)]
pub struct Drain {
    pub delay: Duration,
    pub finish: Duration,
}

/// How long the runtime's leftover tasks get once the drain is over.
const SHUTDOWN_GRACE: Duration = Duration::from_secs(5);

/// Why [`Listening::serve`] returned an error.
#[derive(Debug)]
pub enum ServeError<E> {
    /// Loading the model failed (the caller's error, unchanged).
    Load(E),
    /// The warm-up or the runtime failed.
    Io(std::io::Error),
}

impl Listening {
    pub fn bind(addr: &str) -> std::io::Result<Self> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()?;
        let listener = runtime.block_on(TcpListener::bind(addr))?;
        Ok(Self { runtime, listener })
    }

    /// Starts answering at once, prints `gta1 listening on http://ADDR`, then runs `load` on this thread:
    /// meanwhile `/live` is 200 and `/health` and the API 503 (a probe never times out on a loading pod).
    /// The model then warms up (`/health` stays 503 until a first forward pass has run) and the server runs
    /// until SIGTERM or SIGINT, drained as [`Drain`] says. A signal while loading stops at once (nothing is
    /// in flight). A warm-up that fails stops the server with that error, so that systemd or Kubernetes see
    /// the exit and restart it instead of a server that only answers 500.
    pub fn serve<E>(
        self,
        cfg: Arc<super::ServerConfig>,
        limits: ConnectionLimits,
        drain: Drain,
        load: impl FnOnce() -> Result<Engine, E>,
    ) -> Result<(), ServeError<E>> {
        let local = self.listener.local_addr().map_err(ServeError::Io)?;
        let life = Arc::new(super::Lifecycle::default());
        let full: Arc<OnceLock<Router>> = Arc::default();
        let app = super::switching_router(cfg.clone(), life.clone(), full.clone());
        let open = crate::engine::Metrics::open_connections_gauge();
        let (stop_tx, mut stop_rx) = tokio::sync::watch::channel(false);
        let listener = self.listener;
        let finish = drain.finish;
        let served = {
            let open = open.clone();
            let shutdown = async move {
                let _ = stop_rx.wait_for(|s| *s).await;
            };
            self.runtime
                .spawn(serve(listener, app, limits, open, finish, shutdown))
        };
        eprintln!("gta1 listening on http://{local}");
        tracing::info!(%local, "listening; loading the model");
        // Every SIGTERM/SIGINT from now on bumps `signals`. One before the model is loaded stops at once:
        // nothing is in flight, and the load is not worth waiting for.
        let (signals_tx, mut signals) = tokio::sync::watch::channel(0u32);
        let loaded = full.clone();
        self.runtime.spawn(async move {
            loop {
                shutdown_signal().await;
                if loaded.get().is_none() {
                    tracing::info!("stopped while loading the model");
                    // Exiting runs no destructor: a download's partial file is removed here.
                    crate::grounding::hub::remove_partials();
                    std::process::exit(0);
                }
                signals_tx.send_modify(|n| *n += 1);
            }
        });
        let engine = match load() {
            Ok(e) => e,
            Err(e) => {
                let _ = stop_tx.send(true);
                let _ = self.runtime.block_on(served);
                return Err(ServeError::Load(e));
            }
        };
        engine.metrics.track_connections(&open);
        let state = super::AppState {
            engine: engine.clone(),
            cfg,
            life: life.clone(),
        };
        let _ = full.set(super::router(state));
        let failure = self.runtime.block_on(async move {
            let (failed_tx, failed_rx) = tokio::sync::oneshot::channel::<String>();
            let warm = engine.clone();
            tokio::spawn(async move {
                match warm.warm_up().await {
                    Ok(()) => tracing::info!("model warmed up; ready"),
                    Err(e) => {
                        tracing::error!("warm-up failed: {e}; stopping");
                        let _ = failed_tx.send(e.to_string());
                    }
                }
            });
            let warm_up_failed = async move {
                match failed_rx.await {
                    Ok(why) => why,
                    // Warmed up: only a signal stops the server.
                    Err(_) => std::future::pending().await,
                }
            };
            let failure = tokio::select! {
                _ = signals.changed() => {
                    life.start_draining();
                    tracing::info!(
                        delay_s = drain.delay.as_secs_f64(),
                        "draining: /health answers 503; serving for the drain delay (a second signal ends it)"
                    );
                    tokio::select! {
                        _ = tokio::time::sleep(drain.delay) => {},
                        _ = signals.changed() => {},
                    }
                    None
                },
                why = warm_up_failed => Some(why),
            };
            tracing::info!("no longer accepting connections; finishing the requests in flight");
            let _ = stop_tx.send(true);
            let _ = served.await;
            failure
        });
        // Whatever still runs on the runtime (a blocking image download, say) gets a few seconds, not a wait
        // without end: the process exits within the drain delay + the time to finish + 5 s.
        self.runtime.shutdown_timeout(SHUTDOWN_GRACE);
        match failure {
            Some(why) => Err(ServeError::Io(std::io::Error::other(format!(
                "the model's warm-up failed, so the server stopped: {why}"
            )))),
            None => Ok(()),
        }
    }
}

/// Resolves on SIGINT or SIGTERM.
async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        if let Ok(mut s) = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
        {
            s.recv().await;
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {},
        _ = term => {},
    }
    tracing::info!("shutdown signal");
}

/// Serves `app` on `listener` until `shutdown` resolves; then stops accepting, lets every request in flight
/// finish within `finish` and closes idle connections. `open` counts the connections held.
pub async fn serve(
    listener: TcpListener,
    app: Router,
    limits: ConnectionLimits,
    open: prometheus::IntGauge,
    finish: Duration,
    shutdown: impl Future<Output = ()>,
) {
    let slots = Arc::new(Semaphore::new(limits.max_connections.max(1)));
    let graceful = GracefulShutdown::new();
    let mut http = hyper::server::conn::http1::Builder::new();
    http.timer(TokioTimer::new())
        .header_read_timeout(limits.header_read_timeout);
    tokio::pin!(shutdown);
    loop {
        let slot = tokio::select! {
            slot = slots.clone().acquire_owned() => slot.expect("the semaphore is never closed"),
            _ = &mut shutdown => break,
        };
        let tcp = tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok((tcp, _)) => tcp,
                Err(e) => {
                    // Out of file descriptors and the like: wait a little instead of spinning.
                    tracing::warn!(error = %e, "accept failed");
                    tokio::time::sleep(Duration::from_millis(100)).await;
                    continue;
                }
            },
            _ = &mut shutdown => break,
        };
        let _ = tcp.set_nodelay(true);
        limit_unsent_bytes(&tcp);
        let mut io = TimeoutStream::new(tcp);
        io.set_write_timeout(Some(limits.write_timeout));
        let conn = http.serve_connection(
            TokioIo::new(Box::pin(io)),
            TowerToHyperService::new(app.clone()),
        );
        let conn = graceful.watch(conn);
        let open = open.clone();
        open.inc();
        tokio::spawn(async move {
            if let Err(e) = conn.await {
                tracing::debug!(error = %e, "connection closed with an error");
            }
            open.dec();
            drop(slot);
        });
    }
    drop(listener);
    if tokio::time::timeout(finish, graceful.shutdown())
        .await
        .is_err()
    {
        tracing::warn!(
            open = open.get(),
            "requests still running after the drain's time to finish; closing their connections"
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::body::{Body, Bytes};
    use axum::routing::get;
    use std::io::{Read, Write};

    /// A client that stops reading an endless response is disconnected once a write has waited longer than
    /// the write timeout (the kernel buffers fill first); without the timeout this read would never end.
    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_client_that_stops_reading_is_disconnected() {
        let app = Router::new().route(
            "/endless",
            get(|| async {
                let chunk = Bytes::from(vec![b'x'; 1 << 16]);
                let chunks = std::iter::repeat(chunk).map(Ok::<_, std::convert::Infallible>);
                Body::from_stream(tokio_stream::iter(chunks))
            }),
        );
        let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
        let addr = listener.local_addr().unwrap();
        let limits = ConnectionLimits {
            max_connections: 4,
            header_read_timeout: Duration::from_secs(5),
            write_timeout: Duration::from_millis(500),
        };
        let open = prometheus::IntGauge::new("open", "open").unwrap();
        tokio::spawn(serve(
            listener,
            app,
            limits,
            open.clone(),
            Duration::from_secs(1),
            std::future::pending(),
        ));
        let read = tokio::task::spawn_blocking(move || {
            let mut c = std::net::TcpStream::connect(addr).unwrap();
            c.write_all(b"GET /endless HTTP/1.1\r\nhost: x\r\n\r\n")
                .unwrap();
            std::thread::sleep(Duration::from_secs(2));
            c.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
            let start = std::time::Instant::now();
            let mut buf = vec![0u8; 1 << 16];
            let mut total = 0usize;
            loop {
                match c.read(&mut buf) {
                    Ok(0) => break,
                    Ok(n) => total += n,
                    Err(e) if e.kind() == std::io::ErrorKind::ConnectionReset => break,
                    Err(e) => panic!("stalled without closing: {e}"),
                }
                assert!(
                    start.elapsed() < Duration::from_secs(10),
                    "never disconnected ({total} bytes)"
                );
            }
            total
        });
        let total = read.await.unwrap();
        assert!(total > 0);
        let start = std::time::Instant::now();
        while open.get() != 0 {
            assert!(
                start.elapsed() < Duration::from_secs(2),
                "the connection is still counted"
            );
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    }
}
