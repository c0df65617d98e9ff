//! The web server: the page and the WebSocket, on 127.0.0.1 unless told otherwise.
//!
//! Every request needs the run's random token (`?token=`); a request from another
//! origin (its `Origin` header not this server's) is refused; at most
//! [`MAX_CLIENTS`] sockets are open at once. Each socket has its own
//! [`Session`](crate::session::Session), rendered on its own worker thread
//! ([`crate::worker`]).

use crate::protocol::{self, Reply};
use crate::session::ViewSize;
use crate::worker::{self, Job};
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Query, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use futures_util::{SinkExt as _, StreamExt as _};
use std::collections::HashMap;
use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// The most sockets open at once; more are refused (503).
pub const MAX_CLIENTS: usize = 32;

/// The largest WebSocket message read at all (16 MiB, 0.5 GiB over [`MAX_CLIENTS`]);
/// longer ones close the socket (close code 1009), since a message is read whole before
/// it can be refused. Messages over [`protocol::MAX_MESSAGE_BYTES`] up to this get an
/// error reply and the socket stays open.
pub const MAX_FRAME_BYTES: usize = 16 << 20;

/// The page, with `{{TOKEN}}` where the run's token goes.
const PAGE: &str = include_str!("page.html");

/// What `voltrace view` serves.
#[derive(Clone, Debug)]
pub struct ServeOptions {
    /// The scene file.
    pub scene: PathBuf,
    /// The address to listen on (127.0.0.1 unless `--bind`).
    pub bind: IpAddr,
    /// The port (0: any free one).
    pub port: u16,
    /// The full frames' size over the scene's.
    pub size: ViewSize,
}

/// Why the server could not start.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// The scene does not load.
    #[error(transparent)]
    Scene(#[from] crate::session::SessionError),
    /// The address is taken or not ours.
    #[error("cannot listen on {0}: {1}")]
    Bind(SocketAddr, std::io::Error),
    /// The runtime or the random token could not be had.
    #[error("{0}")]
    Start(String),
}

/// What every handler shares.
struct Shared {
    options: ServeOptions,
    token: String,
    /// The origins allowed (this server's, under each name it has).
    origins: Vec<String>,
    clients: AtomicUsize,
}

/// A running server.
pub struct Running {
    /// The address it listens on.
    pub addr: SocketAddr,
    /// The run's token.
    pub token: String,
    shutdown: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Running {
    /// The page's URL, token included.
    pub fn url(&self) -> String {
        format!("http://{}/?token={}", self.addr, self.token)
    }

    /// The WebSocket's URL, token included.
    pub fn ws_url(&self) -> String {
        format!("ws://{}/ws?token={}", self.addr, self.token)
    }

    /// Serves until the process ends.
    pub fn wait(mut self) {
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }

    /// Stops the server and waits for it.
    pub fn stop(mut self) {
        self.stop_now();
    }

    fn stop_now(&mut self) {
        if let Some(s) = self.shutdown.take() {
            let _ = s.send(());
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        self.stop_now();
    }
}

/// A random token: 128 bits from the operating system, as hex.
pub fn new_token() -> Result<String, ServeError> {
    let mut bytes = [0u8; 16];
    getrandom::fill(&mut bytes).map_err(|e| ServeError::Start(format!("no random token: {e}")))?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

/// Compares in time that does not depend on where the strings differ.
fn same_token(a: &str, b: &str) -> bool {
    a.len() == b.len()
        && a.bytes()
            .zip(b.bytes())
            .fold(0u8, |acc, (x, y)| acc | (x ^ y))
            == 0
}

/// Checks the scene loads, binds, and serves on a thread of its own.
pub fn start(options: ServeOptions) -> Result<Running, ServeError> {
    // The scene must load before anyone connects: its error goes to the terminal
    crate::session::Session::open(&options.scene, options.size)?;
    let token = new_token()?;
    let wanted = SocketAddr::new(options.bind, options.port);
    let listener = std::net::TcpListener::bind(wanted).map_err(|e| ServeError::Bind(wanted, e))?;
    listener
        .set_nonblocking(true)
        .map_err(|e| ServeError::Bind(wanted, e))?;
    let addr = listener
        .local_addr()
        .map_err(|e| ServeError::Bind(wanted, e))?;
    let port = addr.port();
    let mut origins = vec![
        format!("http://127.0.0.1:{port}"),
        format!("http://localhost:{port}"),
        format!("http://[::1]:{port}"),
    ];
    origins.push(format!("http://{addr}"));
    let shared = Arc::new(Shared {
        options,
        token: token.clone(),
        origins,
        clients: AtomicUsize::new(0),
    });
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .thread_name("voltrace-view")
        .enable_all()
        .build()
        .map_err(|e| ServeError::Start(format!("cannot start the server's runtime: {e}")))?;
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    let app = Router::new()
        .route("/", get(page))
        .route("/ws", get(socket))
        .fallback(|| async { (StatusCode::NOT_FOUND, "not found") })
        .with_state(shared);
    let thread = std::thread::Builder::new()
        .name("voltrace-view-server".into())
        .spawn(move || {
            runtime.block_on(async move {
                let listener = match tokio::net::TcpListener::from_std(listener) {
                    Ok(l) => l,
                    Err(e) => {
                        eprintln!("error: cannot listen: {e}");
                        return;
                    }
                };
                // Small messages go out at once (no Nagle delay on the images' tails)
                let listener = axum::serve::ListenerExt::tap_io(listener, |tcp| {
                    let _ = tcp.set_nodelay(true);
                });
                let served = axum::serve(listener, app)
                    .with_graceful_shutdown(async {
                        let _ = rx.await;
                    })
                    .await;
                if let Err(e) = served {
                    eprintln!("error: the server stopped: {e}");
                }
            });
            // Sockets still open end with the runtime
            runtime.shutdown_timeout(std::time::Duration::from_secs(2));
        })
        .map_err(|e| ServeError::Start(format!("cannot start the server thread: {e}")))?;
    Ok(Running {
        addr,
        token,
        shutdown: Some(tx),
        thread: Some(thread),
    })
}

/// Why a request is refused, if it is: the token, then the origin.
fn refuse(
    shared: &Shared,
    query: &HashMap<String, String>,
    headers: &HeaderMap,
) -> Option<Response> {
    let token_ok = query
        .get("token")
        .is_some_and(|t| same_token(t, &shared.token));
    if !token_ok {
        return Some((StatusCode::FORBIDDEN, "missing or wrong token\n").into_response());
    }
    if let Some(origin) = headers.get(header::ORIGIN) {
        // Bound beyond loopback (`--bind`), the page may be asked for under any of the
        // machine's names: its own origin is then the one the request names as Host
        let host = headers
            .get(header::HOST)
            .and_then(|h| h.to_str().ok())
            .filter(|_| !shared.options.bind.is_loopback())
            .map(|h| format!("http://{h}"));
        let ok = origin
            .to_str()
            .is_ok_and(|o| shared.origins.iter().any(|a| a == o) || host.as_deref() == Some(o));
        if !ok {
            return Some((StatusCode::FORBIDDEN, "foreign origin\n").into_response());
        }
    }
    None
}

/// `GET /?token=`: the page.
async fn page(
    State(shared): State<Arc<Shared>>,
    Query(query): Query<HashMap<String, String>>,
    headers: HeaderMap,
) -> Response {
    if let Some(r) = refuse(&shared, &query, &headers) {
        return r;
    }
    let body = PAGE.replace("{{TOKEN}}", &shared.token);
    let mut r = (StatusCode::OK, body).into_response();
    let h = r.headers_mut();
    let set = |h: &mut HeaderMap, k: header::HeaderName, v: &'static str| {
        h.insert(k, HeaderValue::from_static(v));
    };
    set(h, header::CONTENT_TYPE, "text/html; charset=utf-8");
    set(h, header::CACHE_CONTROL, "no-store");
    set(h, header::REFERRER_POLICY, "no-referrer");
    set(h, header::X_FRAME_OPTIONS, "DENY");
    set(h, header::X_CONTENT_TYPE_OPTIONS, "nosniff");
    set(
        h,
        header::CONTENT_SECURITY_POLICY,
        "default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; \
         img-src blob: data:; connect-src 'self'; frame-ancestors 'none'",
    );
    r
}

/// `GET /ws?token=`: the WebSocket.
async fn socket(
    State(shared): State<Arc<Shared>>,
    Query(query): Query<HashMap<String, String>>,
    headers: HeaderMap,
    ws: WebSocketUpgrade,
) -> Response {
    if let Some(r) = refuse(&shared, &query, &headers) {
        return r;
    }
    if shared.clients.fetch_add(1, Ordering::SeqCst) >= MAX_CLIENTS {
        shared.clients.fetch_sub(1, Ordering::SeqCst);
        return (StatusCode::SERVICE_UNAVAILABLE, "too many viewers\n").into_response();
    }
    ws.max_message_size(MAX_FRAME_BYTES)
        .max_frame_size(MAX_FRAME_BYTES)
        .on_upgrade(move |s| async move {
            connection(s, shared.clone()).await;
            shared.clients.fetch_sub(1, Ordering::SeqCst);
        })
}

/// An error reply as a text message.
fn error_message(id: u64, message: String) -> Message {
    let r = Reply::Error { id, message };
    Message::Text(serde_json::to_string(&r).expect("replies serialise").into())
}

/// One socket: its messages parsed and handed to its worker, the worker's messages
/// written back.
async fn connection(socket: WebSocket, shared: Arc<Shared>) {
    let (mut sink, mut stream) = socket.split();
    let (out, mut outgoing) = tokio::sync::mpsc::channel::<Message>(8);
    let (jobs, job_rx) = std::sync::mpsc::channel::<Job>();
    let cancel = Arc::new(AtomicBool::new(false));
    let worker = {
        let (scene, size, out, cancel) = (
            shared.options.scene.clone(),
            shared.options.size,
            out.clone(),
            cancel.clone(),
        );
        std::thread::Builder::new()
            .name("voltrace-view-render".into())
            .spawn(move || worker::run(&scene, size, job_rx, out, cancel))
    };
    if worker.is_err() {
        let _ = sink
            .send(error_message(0, "cannot start a render thread".into()))
            .await;
        return;
    }
    let writer = tokio::spawn(async move {
        while let Some(m) = outgoing.recv().await {
            if sink.send(m).await.is_err() {
                break;
            }
        }
        let _ = sink.close().await;
    });
    while let Some(message) = stream.next().await {
        let reply = match message {
            Ok(Message::Text(text)) => match protocol::parse(text.as_str()) {
                Ok(request) => {
                    let changes = request.op.changes_image();
                    if jobs
                        .send(Job {
                            request,
                            received: Instant::now(),
                        })
                        .is_err()
                    {
                        break;
                    }
                    // A change cancels the render in flight (after it is queued, so
                    // the worker finds it when it stops)
                    if changes {
                        cancel.store(true, Ordering::SeqCst);
                    }
                    None
                }
                Err(e) => Some(error_message(0, e.to_string())),
            },
            Ok(Message::Binary(_)) => Some(error_message(
                0,
                protocol::ProtocolError::Binary.to_string(),
            )),
            Ok(Message::Close(_)) | Err(_) => break,
            Ok(_) => None,
        };
        if let Some(r) = reply {
            if out.send(r).await.is_err() {
                break;
            }
        }
    }
    // The client left: stop the render, end the worker (its queue closes) and the writer
    cancel.store(true, Ordering::SeqCst);
    drop(jobs);
    drop(out);
    writer.abort();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_are_random_hex_and_compared_whole() {
        let (a, b) = (new_token().unwrap(), new_token().unwrap());
        assert_eq!(a.len(), 32);
        assert!(a.bytes().all(|c| c.is_ascii_hexdigit()));
        assert_ne!(a, b);
        assert!(same_token(&a, &a.clone()));
        assert!(!same_token(&a, &b));
        assert!(!same_token(&a, &a[..31]));
        assert!(!same_token("", &a));
    }
}
