//! The accept loop of the ground station, in place of `axum::serve`, for
//! what a field server needs against careless or hostile peers:
//!
//! - a header-read timeout ([`Limits::header_timeout`]): a connection that
//!   has not sent a whole request head within it is closed. hyper starts
//!   the same timer again whenever a kept-alive connection goes idle after
//!   a response, so it is also the idle keep-alive timeout;
//! - a cap on open connections, in total and per peer address: one more is
//!   closed at once, before any byte is read;
//! - the listener never dies: `EMFILE`/`ENFILE` (out of descriptors) and
//!   per-connection errors are logged and the loop goes on after a pause.
//!
//! - TLS when asked ([`serve_tls`], `crate::tls`): the handshake must end
//!   within the header timeout too.
//!
//! WebSocket and MJPEG connections count against the caps while open; the
//! timeouts stop applying once a request is being answered (a stream is
//! one long answer, an upgraded WebSocket leaves hyper).

use axum::Router;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use std::collections::HashMap;
use std::future::Future;
use std::net::IpAddr;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::net::TcpListener;
use tokio_rustls::TlsAcceptor;

/// What one server allows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Time to send a whole request head, and the most a kept-alive
    /// connection may sit idle between requests.
    pub header_timeout: Duration,
    /// Open connections, all peers together.
    pub max_connections: usize,
    /// Open connections from one peer address.
    pub max_per_peer: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            header_timeout: Duration::from_secs(10),
            max_connections: 768,
            max_per_peer: 256,
        }
    }
}

/// The open connections, counted in total and per peer.
#[derive(Debug, Default)]
pub struct ConnectionCount {
    inner: Mutex<(usize, HashMap<IpAddr, usize>)>,
}

/// One admitted connection; dropping it gives its place back.
#[derive(Debug)]
pub struct Admitted {
    count: Arc<ConnectionCount>,
    peer: IpAddr,
}

impl Drop for Admitted {
    fn drop(&mut self) {
        let mut g = self.count.inner.lock().unwrap_or_else(|e| e.into_inner());
        g.0 = g.0.saturating_sub(1);
        if let Some(n) = g.1.get_mut(&self.peer) {
            *n -= 1;
            if *n == 0 {
                g.1.remove(&self.peer);
            }
        }
    }
}

impl ConnectionCount {
    /// A place for one more connection from `peer`, or `None` when either
    /// cap is reached.
    pub fn admit(self: &Arc<Self>, peer: IpAddr, limits: &Limits) -> Option<Admitted> {
        let mut g = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        let from_peer = g.1.get(&peer).copied().unwrap_or(0);
        if g.0 >= limits.max_connections || from_peer >= limits.max_per_peer {
            return None;
        }
        g.0 += 1;
        *g.1.entry(peer).or_insert(0) += 1;
        Some(Admitted {
            count: self.clone(),
            peer,
        })
    }

    /// Open connections now.
    pub fn open(&self) -> usize {
        self.inner.lock().unwrap_or_else(|e| e.into_inner()).0
    }
}

/// Raises the open-file limit to its hard limit, so the caps above (not
/// the descriptor table) decide who is refused. Returns the limit now in
/// force.
pub fn raise_nofile_limit() -> std::io::Result<u64> {
    use nix::sys::resource::{getrlimit, setrlimit, Resource};
    let (soft, hard) = getrlimit(Resource::RLIMIT_NOFILE).map_err(std::io::Error::from)?;
    if soft < hard {
        setrlimit(Resource::RLIMIT_NOFILE, hard, hard).map_err(std::io::Error::from)?;
    }
    Ok(hard.max(soft))
}

/// Whether an accept error means "out of descriptors" (the loop must wait
/// for some to close) rather than one failed connection.
fn out_of_descriptors(e: &std::io::Error) -> bool {
    // EMFILE 24, ENFILE 23 (Linux); std has no ErrorKind for them.
    matches!(e.raw_os_error(), Some(23 | 24))
}

/// Serves `app` on `listener` until `shutdown` completes.
pub async fn serve(
    listener: TcpListener,
    app: Router,
    limits: Limits,
    shutdown: impl Future<Output = ()>,
) {
    let count = Arc::new(ConnectionCount::default());
    serve_counted(listener, app, limits, count, shutdown).await;
}

/// [`serve`] over TLS: each connection's handshake must finish within the
/// header timeout, or the connection is closed.
pub async fn serve_tls(
    listener: TcpListener,
    app: Router,
    limits: Limits,
    tls: TlsAcceptor,
    shutdown: impl Future<Output = ()>,
) {
    let count = Arc::new(ConnectionCount::default());
    accept_loop(listener, app, limits, count, Some(tls), shutdown).await;
}

/// [`serve`] with the connection count given (tests read it).
pub async fn serve_counted(
    listener: TcpListener,
    app: Router,
    limits: Limits,
    count: Arc<ConnectionCount>,
    shutdown: impl Future<Output = ()>,
) {
    accept_loop(listener, app, limits, count, None, shutdown).await;
}

async fn accept_loop(
    listener: TcpListener,
    app: Router,
    limits: Limits,
    count: Arc<ConnectionCount>,
    tls: Option<TlsAcceptor>,
    shutdown: impl Future<Output = ()>,
) {
    tokio::pin!(shutdown);
    let mut refused: u64 = 0;
    loop {
        let accepted = tokio::select! {
            a = listener.accept() => a,
            () = &mut shutdown => return,
        };
        let (tcp, peer) = match accepted {
            Ok(v) => v,
            Err(e) if out_of_descriptors(&e) => {
                tracing::warn!(target: "server", error = %e, "out of file descriptors; accepting again shortly");
                tokio::time::sleep(Duration::from_millis(50)).await;
                continue;
            }
            Err(e) => {
                tracing::debug!(target: "server", error = %e, "accept failed");
                tokio::time::sleep(Duration::from_millis(5)).await;
                continue;
            }
        };
        let Some(admitted) = count.admit(peer.ip(), &limits) else {
            refused += 1;
            if refused.is_power_of_two() {
                tracing::warn!(target: "server", peer = %peer.ip(), refused, "connection cap reached; closing new connections");
            }
            drop(tcp);
            continue;
        };
        let _ = tcp.set_nodelay(true);
        let service = TowerToHyperService::new(app.clone());
        let tls = tls.clone();
        tokio::spawn(async move {
            match tls {
                None => serve_connection(tcp, service, limits).await,
                Some(tls) => {
                    match tokio::time::timeout(limits.header_timeout, tls.accept(tcp)).await {
                        Ok(Ok(stream)) => serve_connection(stream, service, limits).await,
                        Ok(Err(e)) => {
                            tracing::debug!(target: "server", peer = %peer.ip(), error = %e, "TLS handshake failed")
                        }
                        Err(_) => {
                            tracing::debug!(target: "server", peer = %peer.ip(), "TLS handshake timed out")
                        }
                    }
                }
            }
            drop(admitted);
        });
    }
}

/// One connection's HTTP/1.1, plain or inside TLS.
async fn serve_connection<I>(io: I, service: TowerToHyperService<Router>, limits: Limits)
where
    I: tokio::io::AsyncRead + tokio::io::AsyncWrite + Unpin + Send + 'static,
{
    let mut http = hyper::server::conn::http1::Builder::new();
    http.timer(TokioTimer::new())
        .header_read_timeout(limits.header_timeout);
    let conn = http
        .serve_connection(TokioIo::new(io), service)
        .with_upgrades();
    if let Err(e) = conn.await {
        tracing::debug!(target: "server", error = %e, "connection ended");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn caps_count_in_total_and_per_peer_and_places_come_back() {
        let limits = Limits {
            header_timeout: Duration::from_secs(1),
            max_connections: 3,
            max_per_peer: 2,
        };
        let count = Arc::new(ConnectionCount::default());
        let (a, b): (IpAddr, IpAddr) = (
            "127.0.0.1".parse().expect("ip"),
            "127.0.0.2".parse().expect("ip"),
        );
        let a1 = count.admit(a, &limits).expect("a1");
        let _a2 = count.admit(a, &limits).expect("a2");
        assert!(count.admit(a, &limits).is_none(), "per peer");
        let _b1 = count.admit(b, &limits).expect("b1");
        assert!(count.admit(b, &limits).is_none(), "total");
        drop(a1);
        assert_eq!(count.open(), 2);
        assert!(count.admit(b, &limits).is_some(), "a place came back");
    }
}
