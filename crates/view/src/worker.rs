//! A socket's render worker: a thread of its own that applies the client's changes to
//! its [`Session`] and renders, one render in flight. A change arriving mid-render
//! sets the cancel flag; the worker then stops (between pixels), applies every change
//! queued, and starts again.

use crate::protocol::{frame_message, Op, Reply, Request};
use crate::session::{Session, ViewSize};
use axum::extract::ws::Message;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError};
use std::sync::Arc;
use std::time::Instant;

/// A parsed client request and when it arrived.
pub struct Job {
    /// The request.
    pub request: Request,
    /// When the server read it.
    pub received: Instant,
}

/// A reply as a text message.
fn text(r: &Reply) -> Message {
    Message::Text(serde_json::to_string(r).expect("replies serialise").into())
}

/// Runs the worker of one socket until the socket closes (`jobs` or `out` closed).
pub fn run(
    scene: &Path,
    size: ViewSize,
    jobs: Receiver<Job>,
    out: tokio::sync::mpsc::Sender<Message>,
    cancel: Arc<AtomicBool>,
) {
    let send = |m: Message| out.blocking_send(m).is_ok();
    let mut session = match Session::open(scene, size) {
        Ok(s) => s,
        Err(e) => {
            send(text(&Reply::Error {
                id: 0,
                message: e.to_string(),
            }));
            return;
        }
    };
    if !send(text(&Reply::State(Box::new(session.state())))) {
        return;
    }
    // Whether the image on the page is behind the settings
    let mut behind = true;
    let (mut last_id, mut since) = (0u64, Instant::now());
    let mut apply_ms = 0.0;
    loop {
        let mut batch = Vec::new();
        if !behind {
            match jobs.recv() {
                Ok(j) => batch.push(j),
                Err(_) => return,
            }
        }
        cancel.store(false, Ordering::SeqCst);
        let applying = Instant::now();
        loop {
            match jobs.try_recv() {
                Ok(j) => batch.push(j),
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => return,
            }
        }
        let batch_empty = batch.is_empty();
        for job in batch {
            let id = job.request.id;
            match &job.request.op {
                Op::Save { name } => {
                    let reply = match session.save(name) {
                        Ok((files, command)) => Reply::Saved {
                            id,
                            files: files.iter().map(|f| f.display().to_string()).collect(),
                            command,
                        },
                        Err(e) => Reply::Error {
                            id,
                            message: e.to_string(),
                        },
                    };
                    if !send(text(&reply)) {
                        return;
                    }
                }
                op => {
                    let frame_before = session.frame();
                    match session.apply(op) {
                        Ok(()) => {
                            behind = true;
                            last_id = id;
                            since = job.received;
                            // Controls that other controls follow: the page redraws them
                            let redraw = matches!(op, Op::Frame { .. } | Op::Integrator { .. })
                                || session.frame() != frame_before;
                            if redraw && !send(text(&Reply::State(Box::new(session.state())))) {
                                return;
                            }
                        }
                        Err(e) => {
                            let reply = Reply::Error {
                                id,
                                message: e.to_string(),
                            };
                            if !send(text(&reply)) {
                                return;
                            }
                        }
                    }
                }
            }
        }
        if !behind {
            continue;
        }
        if !batch_empty {
            apply_ms = applying.elapsed().as_secs_f64() * 1e3;
        }
        let mut gone = false;
        let result = session.render(&cancel, &mut |mut stage| {
            stage.info.id = last_id;
            stage.info.ms = since.elapsed().as_secs_f64() * 1e3;
            stage.info.apply_ms = apply_ms;
            let bytes = frame_message(&stage.info, &stage.png);
            gone = !send(Message::Binary(bytes.into()));
            !gone
        });
        if gone || out.is_closed() {
            return;
        }
        match result {
            Ok(done) => behind = !done,
            Err(e) => {
                behind = false;
                let reply = Reply::Error {
                    id: last_id,
                    message: e.to_string(),
                };
                if !send(text(&reply)) {
                    return;
                }
            }
        }
    }
}
