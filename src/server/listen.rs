//! Binding, accepting and shutting down, with the limits `axum::serve` leaves open: a cap on open connections, a deadline
//! for each request's headers, and a write timeout that closes a connection whose client stopped reading.
//!
//! hyper starts the header clock when it starts waiting for a request, the next request on a keep-alive
//! connection included, so the same deadline closes idle keep-alive connections and slowloris clients alike.
//! Reading the body has its own deadline (`ServerConfig::body_read_timeout`, enforced in the router).

use axum::Router;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::server::graceful::GracefulShutdown;
use hyper_util::service::TowerToHyperService;
use std::future::Future;
use std::sync::Arc;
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

impl Listening {
    pub fn bind(addr: &str) -> std::io::Result<Self> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()?;
        let listener = runtime.block_on(TcpListener::bind(addr))?;
        Ok(Self { runtime, listener })
    }

    /// Serves the router of `state` until SIGINT or SIGTERM, warming the model up meanwhile (`/health` is
    /// 503 until a first forward pass has run). Prints `gta1 listening on http://ADDR` once accepting. A
    /// warm-up that fails stops the server with that error (after in-flight requests finish), so that
    /// systemd or Kubernetes see the exit and report or restart it instead of a server that only answers 500.
    pub fn serve(self, state: super::AppState, limits: ConnectionLimits) -> std::io::Result<()> {
        let local = self.listener.local_addr()?;
        let engine = state.engine.clone();
        let app = super::router(state);
        let listener = self.listener;
        let failure: std::sync::Arc<std::sync::Mutex<Option<String>>> = Default::default();
        let slot = failure.clone();
        self.runtime.block_on(async move {
            let warm = engine.clone();
            let (failed_tx, failed_rx) = tokio::sync::oneshot::channel::<String>();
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
            let stop = async move {
                tokio::select! {
                    _ = shutdown_signal() => {},
                    why = warm_up_failed => *slot.lock().unwrap() = Some(why),
                }
            };
            eprintln!("gta1 listening on http://{local}");
            tracing::info!(%local, "listening");
            let open = engine.metrics.open_connections.clone();
            serve(listener, app, limits, open, stop).await;
        });
        let why = failure.lock().unwrap().take();
        match why {
            Some(why) => Err(std::io::Error::other(format!(
                "the model's warm-up failed, so the server stopped: {why}"
            ))),
            None => Ok(()),
        }
    }
}

/// Resolves on SIGINT or SIGTERM; the server then stops accepting and lets in-flight requests finish.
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
    tracing::info!("shutdown signal: finishing in-flight requests");
}

/// Serves `app` on `listener` until `shutdown` resolves; then stops accepting, lets every request in flight
/// finish and closes idle connections. `open` counts the connections held.
pub async fn serve(
    listener: TcpListener,
    app: Router,
    limits: ConnectionLimits,
    open: prometheus::IntGauge,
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
    graceful.shutdown().await;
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
