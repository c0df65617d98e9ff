//! # voltrace-view
//!
//! `voltrace view SCENE.toml`: look development at interactive rates. A local web
//! server (axum) serves one page (plain HTML and JavaScript, in the binary) and a
//! WebSocket; the page's controls (camera orbit, pan and zoom, the sun, the sky, the
//! media, the integrator, the display, the animation frame) send changes, and the
//! server renders progressively: a coarse frame first, then the full frame and, for
//! `path`, more samples, each as a PNG. A change cancels the render in flight. Pass 1
//! (the light grids) is kept while only the camera or the display change.
//!
//! - [`protocol`]: the messages, validated once at parse.
//! - [`edit`]: the scene text's edits (toml_edit: comments and layout kept).
//! - [`state`]: the controls the page shows.
//! - [`session`]: a connection's scene, its caches and its progressive render.
//! - [`save`]: the scene, PNG and EXR written beside the scene file.
//! - [`server`] and [`worker`]: the HTTP / WebSocket server and the render threads.
//! - [`bench`]: updates per second measured end to end through the WebSocket, by a
//!   [`client`] as the page's.
#![deny(missing_docs)]

pub mod bench;
pub mod client;
pub mod edit;
mod image_bytes;
pub mod protocol;
pub mod save;
pub mod server;
pub mod session;
pub mod state;
pub mod worker;

pub use server::{start, Running, ServeError, ServeOptions};
pub use session::{Session, SessionError, ViewSize};
