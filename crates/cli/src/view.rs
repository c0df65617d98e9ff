//! `voltrace view`: the live web viewer (crates/view), a thin layer over it.

use anyhow::Result;
use std::net::IpAddr;
use std::path::PathBuf;
use voltrace_view::{ServeOptions, ViewSize};

/// Serve a live viewer of a scene on a local web page.
#[derive(clap::Args, Debug)]
pub struct ViewArgs {
    /// The scene file (TOML; see docs/SCENES.md).
    pub scene: PathBuf,
    /// The port to listen on (0: any free one).
    #[arg(long, default_value_t = 0)]
    pub port: u16,
    /// The address to listen on. Anything but a loopback address lets other machines
    /// reach the viewer (with the token): a warning says so.
    #[arg(long, default_value = "127.0.0.1")]
    pub bind: IpAddr,
    /// Override render.width for the viewer (a saved scene keeps the file's).
    #[arg(long)]
    pub width: Option<usize>,
    /// Override render.height for the viewer (a saved scene keeps the file's).
    #[arg(long)]
    pub height: Option<usize>,
    /// Measure instead of serving: N camera moves and N sun moves through the
    /// WebSocket, one after another, and print the updates per second.
    #[arg(long, value_name = "N")]
    pub bench: Option<usize>,
}

pub fn run(a: ViewArgs) -> Result<()> {
    let options = ServeOptions {
        scene: a.scene.clone(),
        bind: a.bind,
        port: a.port,
        size: ViewSize {
            width: a.width,
            height: a.height,
        },
    };
    if let Some(n) = a.bench {
        if n == 0 {
            anyhow::bail!("--bench N: N must be at least 1");
        }
        for series in voltrace_view::bench::run(options, n)? {
            println!("{series}");
        }
        return Ok(());
    }
    if !a.bind.is_loopback() {
        eprintln!(
            "warning: --bind {}: the viewer is reachable from other machines (anyone with \
             the URL's token can change and save the scene)",
            a.bind
        );
    }
    let server = voltrace_view::start(options)?;
    println!("voltrace view: {}", server.url());
    println!("(Ctrl-C to stop)");
    server.wait();
    Ok(())
}
