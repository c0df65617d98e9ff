//! The viewer in a real browser: headless Chromium driven through WebDriver
//! (chromedriver). The image appears, a drag on it moves the camera and changes the
//! pixels, a slider moves the sun, and a save round-trips (the saved scene opens with
//! the page's camera and sun, and its PNG is the page's image). Screenshots are kept
//! in target/tmp/view-browser/.
//!
//! Without chromedriver on PATH (or at $CHROMEDRIVER) the test prints why and passes,
//! unless VOLTRACE_REQUIRE_BROWSER=1 (as .ci/run sets, after installing Debian's
//! `chromium` and `chromium-driver`).

use fantoccini::actions::{InputSource as _, MouseActions, PointerAction, MOUSE_BUTTON_LEFT};
use fantoccini::{Client, ClientBuilder, Locator};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use voltrace_view::{ServeOptions, ViewSize};

/// The chromedriver to run, if there is one.
fn chromedriver() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("CHROMEDRIVER") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join("chromedriver"))
        .find(|p| p.is_file())
}

/// Kills the chromedriver it holds when dropped.
struct Driver(Child);

impl Drop for Driver {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// A free port on 127.0.0.1.
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A headless Chromium session through a chromedriver of its own (kept running by the
/// returned guard), with a window of `size` ("W,H").
async fn session(exe: &Path, size: &str) -> (Driver, fantoccini::Client) {
    let (driver, port) = start_driver(exe);
    let mut caps = serde_json::Map::new();
    caps.insert(
        "goog:chromeOptions".into(),
        serde_json::json!({"args": ["--headless=new", "--no-sandbox", "--disable-gpu",
            "--disable-dev-shm-usage", format!("--window-size={size}")]}),
    );
    let http = hyper_util::client::legacy::connect::HttpConnector::new();
    let c = ClientBuilder::new(http)
        .capabilities(caps)
        .connect(&format!("http://127.0.0.1:{port}"))
        .await
        .expect("a WebDriver session");
    (driver, c)
}

/// Starts chromedriver and waits until it accepts connections.
fn start_driver(exe: &Path) -> (Driver, u16) {
    let port = free_port();
    let child = Command::new(exe)
        .arg(format!("--port={port}"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {}: {e}", exe.display()));
    let driver = Driver(child);
    let t = Instant::now();
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "chromedriver did not start"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    (driver, port)
}

/// The page's image state: (frames received, id of the last, whether it was the last
/// image of its update and has loaded).
async fn image_state(c: &Client) -> (u64, u64, bool) {
    let v = c
        .execute(
            "const v = document.getElementById('view');
             return [Number(v.dataset.frames || 0), Number(v.dataset.id || 0),
                     v.dataset.done === 'true' && v.complete && v.naturalWidth > 0];",
            vec![],
        )
        .await
        .unwrap();
    let a = v.as_array().unwrap();
    (
        a[0].as_u64().unwrap(),
        a[1].as_u64().unwrap(),
        a[2].as_bool().unwrap(),
    )
}

/// Waits until the page shows the last image of an update after `after_frames`
/// frames, and returns its id.
async fn wait_done(c: &Client, after_frames: u64) -> u64 {
    let t = Instant::now();
    loop {
        let (frames, id, done) = image_state(c).await;
        if frames > after_frames && done {
            // Let any image still on its way arrive (a drag sends several updates)
            tokio::time::sleep(Duration::from_millis(300)).await;
            let again = image_state(c).await;
            if again == (frames, id, done) {
                return id;
            }
            continue;
        }
        assert!(t.elapsed() < Duration::from_secs(60), "no image in 60 s");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// The page image's RGBA pixels, read back through a canvas.
async fn pixels(c: &Client) -> Vec<u8> {
    let v = c
        .execute(
            "const v = document.getElementById('view');
             const k = document.createElement('canvas');
             k.width = v.naturalWidth; k.height = v.naturalHeight;
             const g = k.getContext('2d');
             g.drawImage(v, 0, 0);
             return Array.from(g.getImageData(0, 0, k.width, k.height).data);",
            vec![],
        )
        .await
        .unwrap();
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap() as u8)
        .collect()
}

/// The fraction of pixels whose colour differs.
fn changed(a: &[u8], b: &[u8]) -> f64 {
    assert_eq!(a.len(), b.len());
    let n = a
        .chunks(4)
        .zip(b.chunks(4))
        .filter(|(p, q)| p[..3] != q[..3])
        .count();
    n as f64 / (a.len() / 4) as f64
}

/// Saves a screenshot of the page as an artefact.
async fn screenshot(c: &Client, dir: &Path, name: &str) {
    let png = c.screenshot().await.unwrap();
    std::fs::write(dir.join(name), png).unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_page_renders_orbits_moves_the_sun_and_saves() {
    let Some(exe) = chromedriver() else {
        if std::env::var("VOLTRACE_REQUIRE_BROWSER").as_deref() == Ok("1") {
            panic!("VOLTRACE_REQUIRE_BROWSER=1 but there is no chromedriver on PATH (Debian: apt-get install chromium chromium-driver)");
        }
        eprintln!(
            "skipped: no chromedriver on PATH (Debian: apt-get install chromium \
             chromium-driver; .ci/run installs them and sets VOLTRACE_REQUIRE_BROWSER=1)"
        );
        return;
    };
    let artefacts = Path::new(env!("CARGO_TARGET_TMPDIR")).join("view-browser");
    std::fs::create_dir_all(&artefacts).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("cloud.toml");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cloud.toml"),
        &scene,
    )
    .unwrap();
    let server = voltrace_view::start(ServeOptions {
        scene: scene.clone(),
        bind: "127.0.0.1".parse().unwrap(),
        port: 0,
        size: ViewSize {
            width: Some(192),
            height: Some(160),
        },
    })
    .unwrap();
    let (_driver, c) = session(&exe, "900,640").await;
    c.goto(&server.url()).await.unwrap();

    // The image appears: not black
    let first_id = wait_done(&c, 0).await;
    let before = pixels(&c).await;
    assert_eq!(before.len(), 192 * 160 * 4);
    let lit = before.chunks(4).filter(|p| p[0] > 40 || p[1] > 40).count();
    assert!(lit > 192 * 160 / 20, "only {lit} lit pixels");
    screenshot(&c, &artefacts, "1_first_image.png").await;

    // A drag on the image orbits the camera: new images, other pixels
    let (frames, _, _) = image_state(&c).await;
    let view = c.find(Locator::Id("view")).await.unwrap();
    let mut drag = MouseActions::new("mouse".into())
        .then(PointerAction::MoveToElement {
            element: view.clone(),
            duration: None,
            x: 0.0,
            y: 0.0,
        })
        .then(PointerAction::Down {
            button: MOUSE_BUTTON_LEFT,
        });
    for _ in 0..6 {
        drag = drag.then(PointerAction::MoveBy {
            duration: Some(Duration::from_millis(30)),
            x: 12.0,
            y: 3.0,
        });
    }
    drag = drag.then(PointerAction::Up {
        button: MOUSE_BUTTON_LEFT,
    });
    c.perform_actions(drag).await.unwrap();
    let drag_id = wait_done(&c, frames).await;
    assert!(drag_id > first_id, "the drag sent no change");
    let dragged = pixels(&c).await;
    let f = changed(&before, &dragged);
    assert!(f > 0.05, "the drag changed {:.1}% of the pixels", 100.0 * f);
    screenshot(&c, &artefacts, "2_after_drag.png").await;

    // A slider moves the sun: a click on the elevation slider sets its middle (0 deg)
    let (frames, _, _) = image_state(&c).await;
    let slider = c.find(Locator::Id("sun0-elevation")).await.unwrap();
    let old: f64 = slider
        .prop("value")
        .await
        .unwrap()
        .unwrap()
        .parse()
        .unwrap();
    slider.click().await.unwrap();
    let new: f64 = slider
        .prop("value")
        .await
        .unwrap()
        .unwrap()
        .parse()
        .unwrap();
    assert!((new - old).abs() > 10.0, "elevation {old} -> {new}");
    wait_done(&c, frames).await;
    let sun_moved = pixels(&c).await;
    let f = changed(&dragged, &sun_moved);
    assert!(f > 0.05, "the sun changed {:.1}% of the pixels", 100.0 * f);
    screenshot(&c, &artefacts, "3_after_sun.png").await;

    // Save round-trips: the files beside the scene, the page's camera and sun in the
    // saved scene, and its PNG the page's image
    let name = c.find(Locator::Id("save-name")).await.unwrap();
    name.clear().await.unwrap();
    name.send_keys("browser_look").await.unwrap();
    c.find(Locator::Id("save"))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();
    let t = Instant::now();
    loop {
        let text = c
            .find(Locator::Id("saved"))
            .await
            .unwrap()
            .text()
            .await
            .unwrap();
        if text.starts_with("saved ") {
            break;
        }
        assert!(t.elapsed() < Duration::from_secs(60), "no save: {text:?}");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    screenshot(&c, &artefacts, "4_saved.png").await;
    let saved = dir.path().join("browser_look.toml");
    let reopened = voltrace_view::Session::open(
        &saved,
        ViewSize {
            width: Some(192),
            height: Some(160),
        },
    )
    .unwrap();
    let state = reopened.state();
    // The slider's value, to the 1e-6 the direction is written with
    assert!(
        (state.suns[0].elevation as f64 - new).abs() < 0.01,
        "saved elevation {} against the slider's {new}",
        state.suns[0].elevation
    );
    let original = voltrace_view::Session::open(&scene, ViewSize::default())
        .unwrap()
        .state();
    assert_ne!(state.camera.position, original.camera.position);
    let png = image::open(dir.path().join("browser_look.png"))
        .unwrap()
        .to_rgba8()
        .into_raw();
    assert_eq!(
        changed(&png, &sun_moved),
        0.0,
        "the saved PNG is not the page's image"
    );
    c.close().await.unwrap();
    server.stop();
}

/// Not a check: the screenshot of the guide (docs/GUIDE.md, "Look development"), of
/// $VOLTRACE_VIEW_SCENE (default scenes/demo.toml) at 480 x 270, written to
/// target/tmp/view-browser/guide.png. Run with `cargo test -p voltrace-view --test
/// browser -- --ignored`.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore]
async fn guide_screenshot() {
    let exe = chromedriver().expect("chromedriver on PATH");
    let artefacts = Path::new(env!("CARGO_TARGET_TMPDIR")).join("view-browser");
    std::fs::create_dir_all(&artefacts).unwrap();
    let scene = std::env::var_os("VOLTRACE_VIEW_SCENE")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/demo.toml"));
    let server = voltrace_view::start(ServeOptions {
        scene,
        bind: "127.0.0.1".parse().unwrap(),
        port: 0,
        size: ViewSize {
            width: Some(480),
            height: Some(270),
        },
    })
    .unwrap();
    let (_driver, c) = session(&exe, "840,560").await;
    c.goto(&server.url()).await.unwrap();
    wait_done(&c, 0).await;
    screenshot(&c, &artefacts, "guide.png").await;
    c.close().await.unwrap();
    server.stop();
}
