//! `voltrace view SCENE --bench N`: updates per second, end to end through the
//! WebSocket. A client on this machine connects as the page does, then sends `N`
//! camera moves (an orbit, a step each) and `N` sun moves, one at a time: each waits
//! for the last image of its update (`done`) before the next is sent. The figures are
//! the updates finished per second and the milliseconds from sending an update to its
//! first image and to its last.

use crate::client::{Client, ClientError};
use crate::server::{start, ServeError, ServeOptions};
use std::time::{Duration, Instant};

/// The timings of one kind of update.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// What moved.
    pub what: &'static str,
    /// Updates sent.
    pub updates: usize,
    /// Wall seconds for all of them.
    pub seconds: f64,
    /// Milliseconds to each update's first image, sorted.
    pub first_ms: Vec<f64>,
    /// Milliseconds to each update's last image, sorted.
    pub done_ms: Vec<f64>,
    /// What the server said it reused and rebuilt in the last update.
    pub reused: Vec<String>,
    /// What it rebuilt.
    pub rebuilt: Vec<String>,
    /// The server's milliseconds applying each update (text edit, scene build), sorted.
    pub apply_ms: Vec<f64>,
    /// The server's milliseconds rendering each update's last image, sorted.
    pub render_ms: Vec<f64>,
}

impl Series {
    /// Updates finished per second.
    pub fn per_second(&self) -> f64 {
        self.updates as f64 / self.seconds
    }

    /// The median of sorted values.
    fn median(v: &[f64]) -> f64 {
        v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
    }
}

impl std::fmt::Display for Series {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:6}: {} updates in {:.2} s = {:.1} updates/s; first image median {:.0} ms \
             (max {:.0}), last image median {:.0} ms (max {:.0}); server: applying median {:.1} ms, \
             rendering the last image median {:.0} ms; reused [{}], rebuilt [{}]",
            self.what,
            self.updates,
            self.seconds,
            self.per_second(),
            Self::median(&self.first_ms),
            self.first_ms.last().copied().unwrap_or(f64::NAN),
            Self::median(&self.done_ms),
            self.done_ms.last().copied().unwrap_or(f64::NAN),
            Self::median(&self.apply_ms),
            Self::median(&self.render_ms),
            self.reused.join(", "),
            self.rebuilt.join(", ")
        )
    }
}

/// Why the benchmark failed.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// The server did not start.
    #[error(transparent)]
    Serve(#[from] ServeError),
    /// The socket failed or the server replied with an error.
    #[error(transparent)]
    Client(#[from] ClientError),
}

/// Sends `ops` one at a time (ids from `first_id`), each waiting for its last image.
fn series(
    client: &mut Client,
    what: &'static str,
    first_id: u64,
    ops: Vec<serde_json::Value>,
) -> Result<Series, BenchError> {
    let start = Instant::now();
    let (mut first_ms, mut done_ms) = (Vec::new(), Vec::new());
    let (mut reused, mut rebuilt) = (Vec::new(), Vec::new());
    let (mut apply_ms, mut render_ms) = (Vec::new(), Vec::new());
    for (i, op) in ops.into_iter().enumerate() {
        let id = first_id + i as u64;
        let t0 = Instant::now();
        client.send(id, op)?;
        let mut first = None;
        let (info, _) = client.until_done(id, |_| {
            first.get_or_insert(t0.elapsed().as_secs_f64() * 1e3);
        })?;
        done_ms.push(t0.elapsed().as_secs_f64() * 1e3);
        first_ms.push(first.unwrap_or(f64::NAN));
        apply_ms.push(info.apply_ms);
        render_ms.push(info.render_ms);
        (reused, rebuilt) = (info.reused, info.rebuilt);
    }
    let seconds = start.elapsed().as_secs_f64();
    first_ms.sort_by(f64::total_cmp);
    done_ms.sort_by(f64::total_cmp);
    apply_ms.sort_by(f64::total_cmp);
    render_ms.sort_by(f64::total_cmp);
    Ok(Series {
        what,
        updates: done_ms.len(),
        seconds,
        first_ms,
        done_ms,
        reused,
        rebuilt,
        apply_ms,
        render_ms,
    })
}

/// Starts a server for `options`, connects, and times `updates` camera moves and
/// `updates` sun moves (the scene's first sun; none: camera only).
pub fn run(options: ServeOptions, updates: usize) -> Result<Vec<Series>, BenchError> {
    let server = start(options)?;
    let mut client = Client::connect(&server.ws_url(), None, Duration::from_secs(120))?;
    let state = client.state()?;
    // The first render
    client.until_done(0, |_| {})?;
    // Camera: an orbit about the point looked at, 2 degrees a step
    let c = &state.camera;
    let (p, l) = (glam::Vec3::from(c.position), glam::Vec3::from(c.look_at));
    let camera_ops = (1..=updates)
        .map(|i| {
            let a = (2.0 * i as f32).to_radians();
            let d = p - l;
            let q = l + glam::Vec3::new(
                d.x * a.cos() - d.y * a.sin(),
                d.x * a.sin() + d.y * a.cos(),
                d.z,
            );
            serde_json::json!({"type": "camera", "position": q.to_array(), "look_at": l.to_array()})
        })
        .collect();
    let mut out = vec![series(&mut client, "camera", 1, camera_ops)?];
    if let Some(sun) = state.suns.first() {
        let sun_ops = (1..=updates)
            .map(|i| {
                serde_json::json!({"type": "sun", "light": sun.light,
                    "azimuth": sun.azimuth + 3.0 * i as f32, "elevation": sun.elevation})
            })
            .collect();
        out.push(series(&mut client, "sun", 1_000_001, sun_ops)?);
    }
    client.close();
    server.stop();
    Ok(out)
}
