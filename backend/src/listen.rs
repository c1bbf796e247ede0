//! The accept loop of the ground station, in place of `axum::serve`, for
//! what a field server needs against careless or hostile peers:
//!
//! - a header-read timeout ([`Limits::header_timeout`]): a connection that
//!   sends nothing within it is closed, and so is one whose request head is
//!   not whole within it of its first bytes (so a head sent a byte at a
//!   time has at most twice the timeout). hyper starts the same timer again
//!   whenever a kept-alive connection goes idle after a response, so it is
//!   also the idle keep-alive timeout;
//! - a cap on open connections, in total and per peer address. At a cap, a
//!   new connection takes the place of the oldest one that is not being
//!   answered (one that has sent nothing, is still sending its request
//!   head, or sits idle between requests), which is closed; only when every
//!   counted connection is being answered is the new one closed at once,
//!   unread. So a crowd of idle or slow connections cannot hold the cap
//!   against a client with a request to make (the E-STOP on a fresh
//!   connection): each newcomer pushes out the oldest idler. A connection
//!   whose whole first request head is already waiting in its socket
//!   counts as being answered from the moment that is seen (a peek when it
//!   is accepted, and again when its first bytes arrive). Under a flood
//!   that turns the places over faster than a new connection's task is
//!   first run, a connection pushed out before it was looked at still has
//!   its whole waiting request answered (one over the cap for that long)
//!   and is closed after it: the E-STOP is never the one lost;
//! - the listener never dies: `EMFILE`/`ENFILE` (out of descriptors) and
//!   per-connection errors are logged and the loop goes on after a pause.
//!
//! - TLS when asked ([`serve_tls`], `crate::tls`): the handshake must end
//!   within the header timeout too.
//!
//! An MJPEG stream counts against the caps, as being answered, while open
//! (a stream is one long answer); a WebSocket counts until its upgrade,
//! when its socket leaves hyper and this loop. The timeouts stop applying
//! once a request is being answered.

use axum::Router;
use hyper::body::{Bytes, Frame, Incoming, SizeHint};
use hyper_util::rt::{TokioIo, TokioTimer};
use std::collections::{BTreeMap, HashMap};
use std::convert::Infallible;
use std::future::Future;
use std::net::IpAddr;
use std::pin::Pin;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};
use std::time::Duration;
use tokio::net::TcpListener;
use tokio::sync::Notify;
use tokio_rustls::TlsAcceptor;
use tower::ServiceExt;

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

/// The open connections, counted in total and per peer, oldest first.
#[derive(Debug, Default)]
pub struct ConnectionCount {
    inner: Mutex<Table>,
}

#[derive(Debug, Default)]
struct Table {
    per_peer: HashMap<IpAddr, usize>,
    /// In order of admission: the first idle one is the oldest.
    open: BTreeMap<u64, Arc<Slot>>,
    next_id: u64,
}

impl Table {
    fn remove(&mut self, id: u64) -> Option<Arc<Slot>> {
        let slot = self.open.remove(&id)?;
        if let Some(n) = self.per_peer.get_mut(&slot.peer) {
            *n -= 1;
            if *n == 0 {
                self.per_peer.remove(&slot.peer);
            }
        }
        Some(slot)
    }

    fn full(&self, peer: IpAddr, limits: &Limits) -> (bool, bool) {
        let from_peer = self.per_peer.get(&peer).copied().unwrap_or(0);
        (
            self.open.len() >= limits.max_connections,
            from_peer >= limits.max_per_peer,
        )
    }
}

/// One connection's place.
#[derive(Debug)]
struct Slot {
    peer: IpAddr,
    /// Requests being answered: from the head read to the end of the
    /// response body. A place with none may be given to a newer connection.
    answering: AtomicUsize,
    evicted: Notify,
}

/// One admitted connection; dropping it gives its place back.
#[derive(Debug)]
pub struct Admitted {
    count: Arc<ConnectionCount>,
    id: u64,
    slot: Arc<Slot>,
    /// Whether an older idle connection was closed to make room for this one.
    pub took_idle_place: bool,
}

impl Drop for Admitted {
    fn drop(&mut self) {
        // An evicted connection's place was handed on already.
        let mut g = self.count.inner.lock().unwrap_or_else(|e| e.into_inner());
        g.remove(self.id);
    }
}

impl Admitted {
    /// Marks a request being answered on this connection until the guard
    /// is dropped: meanwhile its place is not given away.
    pub fn answering(&self) -> Answering {
        Answering::new(&self.slot)
    }

    /// Completes once a newer connection has taken this one's place.
    pub async fn evicted(&self) {
        self.slot.evicted.notified().await;
    }

    fn is_answering(&self) -> bool {
        self.slot.answering.load(Ordering::Acquire) > 0
    }
}

/// A request being answered (see [`Admitted::answering`]).
#[derive(Debug)]
pub struct Answering(Arc<Slot>);

impl Answering {
    fn new(slot: &Arc<Slot>) -> Self {
        slot.answering.fetch_add(1, Ordering::AcqRel);
        Self(slot.clone())
    }
}

impl Drop for Answering {
    fn drop(&mut self) {
        self.0.answering.fetch_sub(1, Ordering::AcqRel);
    }
}

impl ConnectionCount {
    /// A place for one more connection from `peer`. At a cap, the oldest
    /// connection not being answered (from `peer` itself when it is the
    /// per-peer cap that is reached) is told to close and its place given
    /// to this one; `None` when there is no such connection.
    pub fn admit(self: &Arc<Self>, peer: IpAddr, limits: &Limits) -> Option<Admitted> {
        let mut g = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        let (total_full, peer_full) = g.full(peer, limits);
        let mut took_idle_place = false;
        if total_full || peer_full {
            let victim = g
                .open
                .iter()
                .find(|(_, s)| {
                    s.answering.load(Ordering::Acquire) == 0 && (!peer_full || s.peer == peer)
                })
                .map(|(id, _)| *id)?;
            if let Some(slot) = g.remove(victim) {
                slot.evicted.notify_one();
            }
            let (total_full, peer_full) = g.full(peer, limits);
            if total_full || peer_full {
                return None;
            }
            took_idle_place = true;
        }
        let id = g.next_id;
        g.next_id += 1;
        let slot = Arc::new(Slot {
            peer,
            answering: AtomicUsize::new(0),
            evicted: Notify::new(),
        });
        g.open.insert(id, slot.clone());
        *g.per_peer.entry(peer).or_insert(0) += 1;
        Some(Admitted {
            count: self.clone(),
            id,
            slot,
            took_idle_place,
        })
    }

    /// Open connections now.
    pub fn open(&self) -> usize {
        self.inner
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .open
            .len()
    }

    /// Open connections with a request being answered now.
    pub fn answering(&self) -> usize {
        let g = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        g.open
            .values()
            .filter(|s| s.answering.load(Ordering::Acquire) > 0)
            .count()
    }
}

/// The listen queue asked of the kernel (which caps it at
/// `net.core.somaxconn`, 4096 on current Linux). tokio's `bind` asks 1024:
/// under a flood of connections the queue fills whenever the accept loop
/// falls behind, and the kernel then drops the SYN of every newcomer,
/// E-STOP included, whose client sends it again only after a second.
pub const BACKLOG: u32 = 4096;

/// Binds `addr` (HOST:PORT, the first of its addresses that binds) with a
/// listen queue of [`BACKLOG`].
pub async fn bind(addr: &str) -> std::io::Result<TcpListener> {
    let mut last = None;
    for a in tokio::net::lookup_host(addr).await? {
        let socket = if a.is_ipv4() {
            tokio::net::TcpSocket::new_v4()?
        } else {
            tokio::net::TcpSocket::new_v6()?
        };
        // As tokio's own bind: a restarted server gets its port back at once.
        socket.set_reuseaddr(true)?;
        match socket.bind(a).and_then(|()| socket.listen(BACKLOG)) {
            Ok(l) => return Ok(l),
            Err(e) => last = Some(e),
        }
    }
    Err(last.unwrap_or_else(|| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "the address resolves to nothing",
        )
    }))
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
    let (mut refused, mut evicted): (u64, u64) = (0, 0);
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
                tracing::warn!(target: "server", peer = %peer.ip(), refused, "connection cap reached and every connection is being answered; closing new connections");
            }
            drop(tcp);
            continue;
        };
        if admitted.took_idle_place {
            evicted += 1;
            if evicted.is_power_of_two() {
                tracing::warn!(target: "server", peer = %peer.ip(), evicted, "connection cap reached; closing the oldest idle connections for new ones");
            }
        }
        let _ = tcp.set_nodelay(true);
        let service = Counted {
            app: app.clone(),
            slot: admitted.slot.clone(),
            first_head: Arc::new(Mutex::new(None)),
        };
        // A head that came in while the connection waited in the listen
        // queue (the usual case under a flood) holds its place from now.
        if tls.is_none() && head_waiting(&tcp) {
            service.hold_first_head(admitted.answering());
        }
        let tls = tls.clone();
        let slot = admitted.slot.clone();
        tokio::spawn(async move {
            // Wait for the first bytes here rather than in hyper, to see
            // whether they are a whole head (not inside TLS: encrypted).
            let mut pushed_out_first = false;
            if tls.is_none() && !service.holds_first_head() {
                tokio::select! {
                    ready = tokio::time::timeout(limits.header_timeout, tcp.readable()) => {
                        if ready.is_err() {
                            tracing::debug!(target: "server", peer = %peer.ip(), "nothing sent within the header timeout");
                            return;
                        }
                    }
                    () = admitted.evicted() => pushed_out_first = true,
                }
                if head_waiting(&tcp) {
                    service.hold_first_head(Answering::new(&slot));
                } else if pushed_out_first {
                    tracing::debug!(target: "server", peer = %peer.ip(), "idle connection closed for a newer one");
                    return;
                }
            }
            if pushed_out_first {
                // Its place went to a newer connection before this task
                // first ran (places turn over faster than that under a
                // flood), but a whole request is waiting: the E-STOP's, it
                // may be. It is answered, one over the cap for that long,
                // and the connection closed.
                let _ = tokio::time::timeout(
                    limits.header_timeout,
                    serve_connection(tcp, service, limits, false),
                )
                .await;
                tracing::debug!(target: "server", peer = %peer.ip(), "answered the request of a connection pushed out before it was read");
                return;
            }
            let served = async {
                match tls {
                    None => serve_connection(tcp, service, limits, true).await,
                    Some(tls) => {
                        match tokio::time::timeout(limits.header_timeout, tls.accept(tcp)).await {
                            Ok(Ok(stream)) => serve_connection(stream, service, limits, true).await,
                            Ok(Err(e)) => {
                                tracing::debug!(target: "server", peer = %peer.ip(), error = %e, "TLS handshake failed")
                            }
                            Err(_) => {
                                tracing::debug!(target: "server", peer = %peer.ip(), "TLS handshake timed out")
                            }
                        }
                    }
                }
            };
            tokio::pin!(served);
            tokio::select! {
                () = &mut served => {}
                () = admitted.evicted() => {
                    // Chosen while idle; a request that came in just then
                    // may finish, within the header timeout. Dropping the
                    // connection closes it.
                    if admitted.is_answering() {
                        let _ = tokio::time::timeout(limits.header_timeout, served).await;
                    }
                    tracing::debug!(target: "server", peer = %peer.ip(), "idle connection closed for a newer one");
                }
            }
            drop(admitted);
        });
    }
}

/// The router, marking its connection's place as answering from each
/// request's head to the end of its response body.
#[derive(Debug, Clone)]
struct Counted {
    app: Router,
    slot: Arc<Slot>,
    /// Holds the place of a connection whose first request head has
    /// arrived but not yet been read, from the moment it was seen until
    /// hyper hands that request to [`Counted::call`].
    first_head: Arc<Mutex<Option<Answering>>>,
}

impl Counted {
    fn hold_first_head(&self, answering: Answering) {
        *self.first_head.lock().unwrap_or_else(|e| e.into_inner()) = Some(answering);
    }

    fn holds_first_head(&self) -> bool {
        self.first_head
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .is_some()
    }
}

/// Whether a whole request head (up to its blank line) is waiting unread in
/// the socket's receive queue. Peeks through a duplicate of the descriptor
/// (std's `peek` is a plain `recv(MSG_PEEK)`, tokio has no non-waiting
/// peek); without a descriptor to spare it says no, and the connection is
/// treated as any other.
fn head_waiting(tcp: &tokio::net::TcpStream) -> bool {
    use std::os::fd::AsFd;
    let Ok(fd) = tcp.as_fd().try_clone_to_owned() else {
        return false;
    };
    let peer = std::net::TcpStream::from(fd);
    let mut buf = [0u8; 4096];
    match peer.peek(&mut buf) {
        Ok(n) => buf[..n].windows(4).any(|w| w == b"\r\n\r\n"),
        Err(_) => false,
    }
}

type Answered = Result<hyper::Response<AnswerBody>, Infallible>;

impl hyper::service::Service<hyper::Request<Incoming>> for Counted {
    type Response = hyper::Response<AnswerBody>;
    type Error = Infallible;
    type Future = Pin<Box<dyn Future<Output = Answered> + Send>>;

    fn call(&self, req: hyper::Request<Incoming>) -> Self::Future {
        let answering = Answering::new(&self.slot);
        // The first head is read: this request's own guard holds the place now.
        self.first_head
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .take();
        let app = self.app.clone();
        Box::pin(async move {
            let resp = app.oneshot(req).await?;
            Ok(resp.map(|body| AnswerBody {
                body,
                _answering: answering,
            }))
        })
    }
}

/// A response body that holds its connection's place as answering until
/// it has been sent (or dropped).
#[derive(Debug)]
struct AnswerBody {
    body: axum::body::Body,
    _answering: Answering,
}

impl hyper::body::Body for AnswerBody {
    type Data = Bytes;
    type Error = axum::Error;

    fn poll_frame(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<Frame<Bytes>, axum::Error>>> {
        Pin::new(&mut self.body).poll_frame(cx)
    }

    fn is_end_stream(&self) -> bool {
        self.body.is_end_stream()
    }

    fn size_hint(&self) -> SizeHint {
        self.body.size_hint()
    }
}

/// One connection's HTTP/1.1, plain or inside TLS.
async fn serve_connection<I>(io: I, service: Counted, limits: Limits, keep_alive: bool)
where
    I: tokio::io::AsyncRead + tokio::io::AsyncWrite + Unpin + Send + 'static,
{
    let mut http = hyper::server::conn::http1::Builder::new();
    http.timer(TokioTimer::new())
        .header_read_timeout(limits.header_timeout)
        .keep_alive(keep_alive);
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

    #[tokio::test]
    async fn bind_takes_a_host_and_port_and_refuses_a_bad_one() {
        let l = bind("127.0.0.1:0").await.expect("binds");
        let addr = l.local_addr().expect("addr");
        assert!(addr.ip().is_loopback() && addr.port() != 0, "{addr}");
        // Accepts like any listener.
        let (client, accepted) = tokio::join!(tokio::net::TcpStream::connect(addr), l.accept());
        assert!(client.is_ok() && accepted.is_ok());
        assert!(bind("127.0.0.1").await.is_err(), "no port");
        assert!(bind("127.0.0.1:99999").await.is_err(), "bad port");
    }

    fn limits(total: usize, per_peer: usize) -> Limits {
        Limits {
            header_timeout: Duration::from_secs(1),
            max_connections: total,
            max_per_peer: per_peer,
        }
    }

    fn ips() -> (IpAddr, IpAddr) {
        (
            "127.0.0.1".parse().expect("ip"),
            "127.0.0.2".parse().expect("ip"),
        )
    }

    fn evicted(a: &Admitted) -> bool {
        futures_util::FutureExt::now_or_never(a.evicted()).is_some()
    }

    #[test]
    fn caps_count_in_total_and_per_peer_and_places_come_back() {
        let limits = limits(3, 2);
        let count = Arc::new(ConnectionCount::default());
        let (a, b) = ips();
        // Every connection is being answered: nobody's place can be taken.
        let a1 = count.admit(a, &limits).expect("a1");
        let _a1_busy = a1.answering();
        let a2 = count.admit(a, &limits).expect("a2");
        let _a2_busy = a2.answering();
        assert!(count.admit(a, &limits).is_none(), "per peer");
        let b1 = count.admit(b, &limits).expect("b1");
        let _b1_busy = b1.answering();
        assert!(count.admit(b, &limits).is_none(), "total");
        assert_eq!(count.answering(), 3);
        drop(a1);
        assert_eq!(count.open(), 2);
        assert!(count.admit(b, &limits).is_some(), "a place came back");
    }

    #[test]
    fn at_a_cap_the_oldest_idle_connection_gives_its_place_to_a_new_one() {
        let limits = limits(10, 2);
        let count = Arc::new(ConnectionCount::default());
        let (a, b) = ips();
        let b1 = count.admit(b, &limits).expect("b1");
        let a1 = count.admit(a, &limits).expect("a1");
        let a2 = count.admit(a, &limits).expect("a2");
        let a2_busy = a2.answering();
        // a's cap: its oldest idle connection (a1) goes, not b's, not the busy a2.
        let a3 = count.admit(a, &limits).expect("a3 takes a1's place");
        assert!(a3.took_idle_place);
        assert!(evicted(&a1) && !evicted(&a2) && !evicted(&b1));
        assert_eq!(count.open(), 3);
        drop(a1);
        assert_eq!(count.open(), 3, "an evicted place is not given back twice");
        // Answered, a2 may go in its turn; a3 is busy now.
        let _a3_busy = a3.answering();
        drop(a2_busy);
        let a4 = count.admit(a, &limits).expect("a4 takes a2's place");
        assert!(evicted(&a2) && !evicted(&a3));
        // The total cap takes the oldest idle connection of any peer.
        let limits = Limits {
            max_connections: 3,
            ..limits
        };
        let c = "127.0.0.3".parse().expect("ip");
        let _c1 = count.admit(c, &limits).expect("c1 takes b1's place");
        assert!(evicted(&b1) && !evicted(&a4));
        assert_eq!(count.open(), 3);
    }
}
