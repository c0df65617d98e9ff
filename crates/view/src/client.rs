//! A blocking WebSocket client of the viewer, as the page talks to it: for the
//! benchmark and the tests.

use crate::protocol::{split_frame, FrameInfo, Reply};
use crate::state::ViewState;
use std::net::TcpStream;
use std::time::Duration;
use tungstenite::client::IntoClientRequest as _;
use tungstenite::{Message, WebSocket};

/// What the server sent.
#[derive(Debug)]
pub enum Event {
    /// A JSON reply.
    Reply(Reply),
    /// An image and its header.
    Frame(FrameInfo, Vec<u8>),
}

/// Why the client failed.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// The connection or the handshake failed (a refusal has its HTTP status).
    #[error("{0}")]
    Socket(String),
    /// The handshake was refused with this HTTP status.
    #[error("refused with HTTP {0}")]
    Refused(u16),
    /// The server replied with an error.
    #[error("the server: {0}")]
    Server(String),
}

/// A connected client.
pub struct Client {
    ws: WebSocket<TcpStream>,
}

impl Client {
    /// Connects to `url` (`ws://host:port/ws?token=...`), sending `origin` as the
    /// `Origin` header when given; reads time out after `timeout`.
    pub fn connect(
        url: &str,
        origin: Option<&str>,
        timeout: Duration,
    ) -> Result<Self, ClientError> {
        let mut request = url
            .into_client_request()
            .map_err(|e| ClientError::Socket(e.to_string()))?;
        if let Some(o) = origin {
            let v = o
                .parse()
                .map_err(|_| ClientError::Socket(format!("bad origin {o:?}")))?;
            request.headers_mut().insert("Origin", v);
        }
        let host = request.uri().host().unwrap_or("127.0.0.1").to_owned();
        let port = request.uri().port_u16().unwrap_or(80);
        let stream = TcpStream::connect((host.as_str(), port))
            .map_err(|e| ClientError::Socket(format!("cannot connect: {e}")))?;
        stream
            .set_read_timeout(Some(timeout))
            .map_err(|e| ClientError::Socket(e.to_string()))?;
        stream.set_nodelay(true).ok();
        match tungstenite::client::client(request, stream) {
            Ok((ws, _)) => Ok(Client { ws }),
            Err(tungstenite::HandshakeError::Failure(tungstenite::Error::Http(r))) => {
                Err(ClientError::Refused(r.status().as_u16()))
            }
            Err(e) => Err(ClientError::Socket(e.to_string())),
        }
    }

    /// Sends raw text.
    pub fn send_text(&mut self, text: &str) -> Result<(), ClientError> {
        self.ws
            .send(Message::Text(text.into()))
            .map_err(|e| ClientError::Socket(e.to_string()))
    }

    /// Sends a binary message.
    pub fn send_binary(&mut self, bytes: Vec<u8>) -> Result<(), ClientError> {
        self.ws
            .send(Message::Binary(bytes.into()))
            .map_err(|e| ClientError::Socket(e.to_string()))
    }

    /// Sends operation `op` (JSON) with `id`.
    pub fn send(&mut self, id: u64, op: serde_json::Value) -> Result<(), ClientError> {
        self.send_text(&serde_json::json!({ "id": id, "op": op }).to_string())
    }

    /// The next reply or image.
    pub fn next_event(&mut self) -> Result<Event, ClientError> {
        loop {
            let m = self
                .ws
                .read()
                .map_err(|e| ClientError::Socket(e.to_string()))?;
            match m {
                Message::Text(t) => {
                    let r = serde_json::from_str(t.as_str())
                        .map_err(|e| ClientError::Socket(format!("bad reply {t}: {e}")))?;
                    return Ok(Event::Reply(r));
                }
                Message::Binary(b) => {
                    let (info, png) = split_frame(&b)
                        .ok_or_else(|| ClientError::Socket("a malformed frame".into()))?;
                    return Ok(Event::Frame(info, png.to_vec()));
                }
                Message::Close(_) => return Err(ClientError::Socket("closed".into())),
                _ => {}
            }
        }
    }

    /// Reads the first message, the scene's controls.
    pub fn state(&mut self) -> Result<ViewState, ClientError> {
        match self.next_event()? {
            Event::Reply(Reply::State(s)) => Ok(*s),
            Event::Reply(Reply::Error { message, .. }) => Err(ClientError::Server(message)),
            other => Err(ClientError::Socket(format!(
                "expected the state, got {other:?}"
            ))),
        }
    }

    /// Reads until the last image of request `id`, calling `seen` with each image of
    /// it; an error reply is an error.
    pub fn until_done(
        &mut self,
        id: u64,
        mut seen: impl FnMut(&FrameInfo),
    ) -> Result<(FrameInfo, Vec<u8>), ClientError> {
        loop {
            match self.next_event()? {
                Event::Frame(info, png) if info.id == id => {
                    seen(&info);
                    if info.done {
                        return Ok((info, png));
                    }
                }
                Event::Reply(Reply::Error { message, .. }) => {
                    return Err(ClientError::Server(message))
                }
                _ => {}
            }
        }
    }

    /// Reads until the next reply that is not the state (an error or a save), skipping
    /// images.
    pub fn reply(&mut self) -> Result<Reply, ClientError> {
        loop {
            match self.next_event()? {
                Event::Reply(Reply::State(_)) | Event::Frame(..) => {}
                Event::Reply(r) => return Ok(r),
            }
        }
    }

    /// Closes the socket.
    pub fn close(mut self) {
        let _ = self.ws.close(None);
        let _ = self.ws.flush();
    }
}
