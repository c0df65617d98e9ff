//! The viewer's server over real sockets: the token and the origin, malformed and
//! oversized messages, save names, many clients at once, clients that leave
//! mid-render, and the light pass kept when only the camera moves.

use serde_json::json;
use std::io::{Read as _, Write as _};
use std::path::{Path, PathBuf};
use std::time::Duration;
use voltrace_view::client::{Client, ClientError, Event};
use voltrace_view::protocol::Reply;
use voltrace_view::{Running, ServeOptions, ViewSize};

const TIMEOUT: Duration = Duration::from_secs(60);

/// The test scene copied into a fresh folder (saves go beside it).
fn scene() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cloud.toml");
    let path = dir.path().join("cloud.toml");
    std::fs::copy(src, &path).unwrap();
    (dir, path)
}

fn serve(path: &Path) -> Running {
    voltrace_view::start(ServeOptions {
        scene: path.to_owned(),
        bind: "127.0.0.1".parse().unwrap(),
        port: 0,
        size: ViewSize::default(),
    })
    .unwrap()
}

/// A connected client past the state and the first image.
fn ready(server: &Running) -> Client {
    let mut c = Client::connect(&server.ws_url(), None, TIMEOUT).unwrap();
    c.state().unwrap();
    c.until_done(0, |_| {}).unwrap();
    c
}

/// The status code of a plain HTTP GET of `target`, with extra header lines.
fn get(server: &Running, target: &str, headers: &str) -> (u16, String) {
    let mut s = std::net::TcpStream::connect(server.addr).unwrap();
    s.set_read_timeout(Some(TIMEOUT)).unwrap();
    write!(
        s,
        "GET {target} HTTP/1.1\r\nHost: {}\r\n{headers}Connection: close\r\n\r\n",
        server.addr
    )
    .unwrap();
    let mut text = String::new();
    s.read_to_string(&mut text).unwrap();
    let code = text
        .split(' ')
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    (code, text)
}

fn camera(x: f32) -> serde_json::Value {
    json!({"type": "camera", "position": [x, -1.4, 0.3], "look_at": [0.5, 0.5, 0.2]})
}

#[test]
fn the_page_needs_the_token_and_its_own_origin() {
    let (_dir, path) = scene();
    let server = serve(&path);
    let token = server.token.clone();
    assert_eq!(get(&server, "/", "").0, 403);
    assert_eq!(get(&server, "/?token=", "").0, 403);
    assert_eq!(
        get(&server, "/?token=0123456789abcdef0123456789abcdef", "").0,
        403
    );
    let wrong_len = &token[..31];
    assert_eq!(get(&server, &format!("/?token={wrong_len}"), "").0, 403);
    let (code, body) = get(&server, &format!("/?token={token}"), "");
    assert_eq!(code, 200, "{body}");
    assert!(body.contains("<title>voltrace view</title>"));
    assert!(body.contains(&format!("const TOKEN = \"{token}\"")));
    assert!(body
        .to_ascii_lowercase()
        .contains("content-security-policy"));
    let foreign = "Origin: http://evil.example\r\n";
    assert_eq!(get(&server, &format!("/?token={token}"), foreign).0, 403);
    let own = format!("Origin: http://127.0.0.1:{}\r\n", server.addr.port());
    assert_eq!(get(&server, &format!("/?token={token}"), &own).0, 200);
    // No other path serves anything, files included
    assert_eq!(
        get(&server, &format!("/../cloud.toml?token={token}"), "").0,
        404
    );
    assert_eq!(
        get(&server, &format!("/cloud.toml?token={token}"), "").0,
        404
    );
}

#[test]
fn the_socket_needs_the_token_and_its_own_origin() {
    let (_dir, path) = scene();
    let server = serve(&path);
    let base = format!("ws://{}/ws", server.addr);
    let refused = |url: &str, origin: Option<&str>| match Client::connect(url, origin, TIMEOUT) {
        Err(ClientError::Refused(code)) => code,
        Err(e) => panic!("{url}: {e}"),
        Ok(_) => panic!("{url} {origin:?}: connected"),
    };
    assert_eq!(refused(&base, None), 403);
    assert_eq!(refused(&format!("{base}?token=nope"), None), 403);
    assert_eq!(refused(&server.ws_url(), Some("http://evil.example")), 403);
    assert_eq!(
        refused(
            &server.ws_url(),
            Some(&format!("http://127.0.0.1:{}.evil", server.addr.port()))
        ),
        403
    );
    let own = format!("http://localhost:{}", server.addr.port());
    let mut c = Client::connect(&server.ws_url(), Some(&own), TIMEOUT).unwrap();
    let state = c.state().unwrap();
    assert_eq!((state.width, state.height), (64, 64));
    assert_eq!(state.suns.len(), 1);
    assert_eq!(state.media.len(), 1);
}

#[test]
fn malformed_and_oversized_messages_get_errors_and_the_socket_stays_open() {
    let (_dir, path) = scene();
    let server = serve(&path);
    let mut c = ready(&server);
    let error = |c: &mut Client| match c.reply().unwrap() {
        Reply::Error { message, .. } => message,
        other => panic!("{other:?}"),
    };
    c.send_text("garbage").unwrap();
    assert!(error(&mut c).starts_with("malformed message"));
    c.send_text(&"x".repeat(100_000)).unwrap();
    assert!(error(&mut c).contains("at most 8192"), "oversized");
    c.send_text(&"x".repeat(3 << 20)).unwrap();
    assert!(error(&mut c).contains("at most 8192"), "3 MiB");
    c.send_binary(vec![0u8; 1000]).unwrap();
    assert!(error(&mut c).starts_with("binary messages are not accepted"));
    c.send_text(r#"{"op": {"type": "medium", "medium": 0, "kappa": -1}}"#)
        .unwrap();
    assert!(error(&mut c).starts_with("medium.kappa: -1"));
    c.send_text(r#"{"op": {"type": "medium", "medium": 5, "kappa": 1}}"#)
        .unwrap();
    assert!(error(&mut c).contains("no medium[5]"));
    c.send_text(r#"{"op": {"type": "sun", "light": 0, "azimuth": "NaN", "elevation": 0}}"#)
        .unwrap();
    assert!(error(&mut c).starts_with("malformed message"));
    // Still served: a change renders
    c.send(7, camera(0.4)).unwrap();
    let (info, png) = c.until_done(7, |_| {}).unwrap();
    assert_eq!((info.width, info.height), (64, 64));
    assert!(png.starts_with(b"\x89PNG"));
}

#[test]
fn save_names_cannot_reach_outside_the_scene_folder() {
    let (dir, path) = scene();
    let server = serve(&path);
    let mut c = ready(&server);
    let outside = dir.path().parent().unwrap().to_owned();
    let bad = [
        "../evil",
        "..",
        "a/b",
        "/tmp/evil",
        "evil.toml",
        "..\\evil",
        "-rf",
        "",
        "%2e%2e%2fevil",
        "cloud\u{0}x",
    ];
    for (i, name) in bad.iter().enumerate() {
        c.send(100 + i as u64, json!({"type": "save", "name": name}))
            .unwrap();
        match c.reply().unwrap() {
            Reply::Error { message, .. } => {
                assert!(message.starts_with("save.name"), "{name}: {message}")
            }
            other => panic!("{name}: {other:?}"),
        }
    }
    // The scene file itself is not overwritten
    c.send(120, json!({"type": "save", "name": "cloud"}))
        .unwrap();
    assert!(
        matches!(c.reply().unwrap(), Reply::Error { message, .. } if message.contains("scene file itself"))
    );
    for f in ["evil.toml", "evil.png", "evil.exr", "evil.toml.toml"] {
        assert!(!outside.join(f).exists(), "{f}");
    }
    let files: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(files, vec!["cloud.toml".to_string()]);
    c.send(121, json!({"type": "save", "name": "look_1"}))
        .unwrap();
    match c.reply().unwrap() {
        Reply::Saved { files, .. } => assert_eq!(files.len(), 3),
        other => panic!("{other:?}"),
    }
    for f in ["look_1.toml", "look_1.png", "look_1.exr"] {
        assert!(dir.path().join(f).is_file(), "{f}");
    }
}

#[test]
fn twenty_clients_at_once_each_get_their_images() {
    let (_dir, path) = scene();
    let server = serve(&path);
    let url = server.ws_url();
    let threads: Vec<_> = (0..20)
        .map(|i| {
            let url = url.clone();
            std::thread::spawn(move || {
                let mut c = Client::connect(&url, None, Duration::from_secs(120)).unwrap();
                c.state().unwrap();
                c.until_done(0, |_| {}).unwrap();
                c.send(1, camera(0.3 + 0.02 * i as f32)).unwrap();
                let (info, png) = c.until_done(1, |_| {}).unwrap();
                assert_eq!(info.id, 1);
                assert!(png.starts_with(b"\x89PNG"));
                c.close();
            })
        })
        .collect();
    for t in threads {
        t.join().unwrap();
    }
}

#[test]
fn clients_that_leave_mid_render_free_their_place() {
    let (_dir, path) = scene();
    let server = serve(&path);
    // More clients than may be open at once, each leaving with a long render in
    // flight: a path render of 4096 samples per pixel (minutes on this machine)
    let t = std::time::Instant::now();
    for i in 0..(voltrace_view::server::MAX_CLIENTS + 8) {
        let mut c = Client::connect(&server.ws_url(), None, TIMEOUT).unwrap();
        c.state().unwrap();
        c.send(1, camera(0.2 + 0.01 * i as f32)).unwrap();
        c.send(
            2,
            json!({"type": "medium", "medium": 0, "kappa": 30.0 + i as f32}),
        )
        .unwrap();
        c.send(
            3,
            json!({"type": "integrator", "name": "path", "spp": 4096}),
        )
        .unwrap();
        // The long render is under way once its first image is here
        loop {
            match c.next_event().unwrap() {
                Event::Frame(info, _) if info.id == 3 => {
                    assert!(!info.done);
                    break;
                }
                Event::Reply(Reply::Error { message, .. }) => panic!("{message}"),
                _ => {}
            }
        }
        drop(c);
    }
    // Still served, and soon: the renders left behind were cancelled (left running,
    // they hold up the next clients: 46 s here instead of under 1 s)
    let mut c = ready(&server);
    c.send(4, camera(0.45)).unwrap();
    c.until_done(4, |_| {}).unwrap();
    assert!(
        t.elapsed() < Duration::from_secs(20),
        "{:?}: the abandoned renders went on",
        t.elapsed()
    );
}

#[test]
fn a_camera_move_keeps_the_light_pass_and_a_sun_move_rebuilds_it() {
    let (_dir, path) = scene();
    let server = serve(&path);
    let mut c = ready(&server);
    let mut reused = Vec::new();
    c.send(1, camera(0.4)).unwrap();
    let (info, png_a) = c.until_done(1, |i| reused.push(i.reused.clone())).unwrap();
    assert!(info.reused.contains(&"light pass".to_string()), "{info:?}");
    assert!(info.rebuilt.is_empty(), "{info:?}");
    c.send(
        2,
        json!({"type": "sun", "light": 0, "azimuth": 10.0, "elevation": 30.0}),
    )
    .unwrap();
    let mut stages = Vec::new();
    let (info, png_b) = c.until_done(2, |i| stages.push(i.clone())).unwrap();
    assert!(
        info.rebuilt.iter().any(|r| r.starts_with("light pass")),
        "{info:?}"
    );
    assert_ne!(png_a, png_b);
    // A coarse frame (when the full one is predicted slow) takes quarter-resolution
    // light grids (session.rs tests it for certain)
    if stages.len() == 2 {
        assert!(
            stages[0].rebuilt[0].starts_with("coarse light pass"),
            "{stages:?}"
        );
    }
    // A change cancels the render in flight: of three changes sent at once, the
    // images end with the last one's
    c.send(3, camera(0.3)).unwrap();
    c.send(4, camera(0.35)).unwrap();
    c.send(5, json!({"type": "display", "exposure": 1.0}))
        .unwrap();
    loop {
        match c.next_event().unwrap() {
            Event::Frame(info, _) if info.done && info.id == 5 => break,
            Event::Reply(Reply::Error { message, .. }) => panic!("{message}"),
            _ => {}
        }
    }
}

#[test]
fn path_refines_with_more_samples_and_a_falling_error() {
    let (_dir, path) = scene();
    let server = serve(&path);
    let mut c = ready(&server);
    c.send(1, json!({"type": "integrator", "name": "path", "spp": 16}))
        .unwrap();
    let mut seen = Vec::new();
    c.until_done(1, |i| seen.push(i.clone())).unwrap();
    let stages: Vec<(&str, usize, usize)> = seen
        .iter()
        .map(|i| (i.stage.as_str(), i.width, i.spp))
        .collect();
    assert_eq!(
        stages,
        vec![
            ("coarse", 16, 1),
            ("full", 64, 1),
            ("refine", 64, 4),
            ("refine", 64, 16)
        ]
    );
    assert!(seen.iter().all(|i| i.target_spp == 16));
    // One sample estimates no variance; then about 1/sqrt(spp): halved with each
    // fourfold of samples (0.7: within the noise of the estimate)
    assert!(seen[..2].iter().all(|i| i.rel_error.is_none()));
    let (e4, e16) = (seen[2].rel_error.unwrap(), seen[3].rel_error.unwrap());
    assert!(e4 > 0.0 && e16 < 0.7 * e4, "{e4} {e16}");
}
