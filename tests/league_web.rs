//! The league server's standings page in headless Chromium, driven over
//! WebDriver (Debian's `chromium` and `chromium-driver`, which `.ci/run`
//! installs): the page is opened before any bout is played, then an actor
//! plays a small round robin and the page fills itself from the server
//! (standings rows, the payoff heat map, progress to the end, Elo over
//! time, replay links that serve an MCAP). A screenshot is saved as a test
//! artefact: `target/tmp/league-standings.png`.

mod common;

use common::league::TestLeague;
use common::{ChildGuard, all_logs, free_port, spawn_command};
use fantoccini::{ClientBuilder, Locator};
use std::io::{Read, Write};
use std::path::Path;
use std::time::{Duration, Instant};

const MANIFEST: &str = r#"
name = "web-test"
participants = ["standing", "idle", "boxer"]
format = "round-robin"
bouts_per_pairing = 8
seed = 2
engine = "rapier"

[bout]
seconds = 2.0
spawn_distance = [0.7, 0.9]
"#;

const CHROMEDRIVER: &str = "/usr/bin/chromedriver";

/// `GET path` on `addr` over plain HTTP/1.0: (status line, body).
fn http_get(addr: &str, path: &str) -> (String, Vec<u8>) {
    let mut s = std::net::TcpStream::connect(addr).expect("connect to the page's server");
    write!(s, "GET {path} HTTP/1.0\r\nHost: {addr}\r\n\r\n").unwrap();
    let mut bytes = Vec::new();
    s.read_to_end(&mut bytes).unwrap();
    let split = bytes
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .expect("a header");
    let head = String::from_utf8_lossy(&bytes[..split]).to_string();
    (
        head.lines().next().unwrap_or("").to_string(),
        bytes[split + 4..].to_vec(),
    )
}

/// Polls `f` until it gives `Some`, for up to `timeout`.
async fn until<T, F: std::future::Future<Output = Option<T>>>(
    what: &str,
    timeout: Duration,
    logs: impl Fn() -> String,
    mut f: impl FnMut() -> F,
) -> T {
    let deadline = Instant::now() + timeout;
    loop {
        if let Some(v) = f().await {
            return v;
        }
        assert!(
            Instant::now() < deadline,
            "timed out after {timeout:?} waiting for {what}\n{}",
            logs()
        );
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
}

#[tokio::test(flavor = "current_thread")]
async fn the_standings_page_fills_from_the_server_and_updates_live() {
    assert!(
        Path::new(CHROMEDRIVER).is_file(),
        "{CHROMEDRIVER} is missing: install Debian's chromium and chromium-driver (.ci/run does)"
    );
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scripted = [
        ("standing", "standing"),
        ("idle", "idle"),
        ("boxer", "clip:guard,jab,cross"),
    ];
    let league = TestLeague::new(d, &scripted, MANIFEST, "league-web");
    let http = format!("127.0.0.1:{}", free_port());
    let server = league.server("server", &["--http", &http, "--resamples", "100"]);
    let driver_port = free_port();
    let profile = d.join("chromium-profile");
    let driver = spawn_command(
        d,
        "chromedriver",
        std::process::Command::new(CHROMEDRIVER).arg(format!("--port={driver_port}")),
    );
    let logs = |cs: &[&ChildGuard]| all_logs(cs);
    let caps = serde_json::json!({
        "goog:chromeOptions": {
            "binary": "/usr/bin/chromium",
            "args": [
                "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic",
                "--no-first-run", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--window-size=1300,1900",
                format!("--user-data-dir={}", profile.display()),
            ],
        }
    });
    let caps = caps.as_object().unwrap().clone();
    let browser = until(
        "chromedriver",
        Duration::from_secs(30),
        || logs(&[&driver]),
        || {
            let caps = caps.clone();
            let url = format!("http://127.0.0.1:{driver_port}");
            async move {
                ClientBuilder::new(hyper_util::client::legacy::connect::HttpConnector::new())
                    .capabilities(caps)
                    .connect(&url)
                    .await
                    .ok()
            }
        },
    )
    .await;
    let page = format!("http://{http}/");
    until(
        "the page",
        Duration::from_secs(30),
        || logs(&[&server]),
        || {
            let (b, p) = (&browser, &page);
            async move { b.goto(p).await.ok() }
        },
    )
    .await;
    // Before any bout: the progress reads 0 of 24.
    let progress = |b: &fantoccini::Client| {
        let b = b.clone();
        async move {
            b.find(Locator::Id("progress-text"))
                .await
                .ok()?
                .text()
                .await
                .ok()
        }
    };
    until(
        "0 / 24 on the page",
        Duration::from_secs(30),
        || logs(&[&server]),
        || {
            let p = progress(&browser);
            async move { p.await.filter(|t| t == "0 / 24 bouts stored") }
        },
    )
    .await;

    // An actor plays the tournament; the page follows without a reload.
    let actor = league.actor("web-actor");
    until(
        "24 / 24 on the page",
        Duration::from_secs(300),
        || logs(&[&server, &actor]),
        || {
            let p = progress(&browser);
            async move { p.await.filter(|t| t == "24 / 24 bouts stored") }
        },
    )
    .await;
    // Another refresh so that the last rating snapshot is drawn.
    tokio::time::sleep(Duration::from_secs(3)).await;

    let rows = browser
        .find_all(Locator::Css("#standings tbody tr"))
        .await
        .unwrap();
    assert_eq!(rows.len(), 3, "one standings row per participant");
    let mut names = Vec::new();
    for r in &rows {
        let text = r.text().await.unwrap();
        names.push(text.split_whitespace().nth(1).unwrap_or("").to_string());
    }
    names.sort();
    assert_eq!(names, ["boxer", "idle", "standing"]);
    for r in &rows {
        let bouts = r.find(Locator::Css("td:nth-child(5)")).await.unwrap();
        assert_eq!(
            bouts.text().await.unwrap(),
            "16",
            "16 bouts per participant"
        );
    }

    // The heat map: 6 coloured cells off the diagonal, 3 empty on it.
    let cells = browser
        .find_all(Locator::Css("#heatmap rect.cell"))
        .await
        .unwrap();
    assert_eq!(cells.len(), 9);
    let mut coloured = 0;
    for c in &cells {
        let class = c.attr("class").await.unwrap().unwrap_or_default();
        let fill = c.attr("fill").await.unwrap().unwrap_or_default();
        if !class.contains("empty") {
            assert!(fill.starts_with("rgb("), "a score colour: {fill}");
            coloured += 1;
        }
    }
    assert_eq!(coloured, 6);
    let lines = browser
        .find_all(Locator::Css("#history polyline"))
        .await
        .unwrap();
    assert_eq!(lines.len(), 3, "an Elo line per participant");

    // A replay link serves an MCAP of that bout.
    let link = browser
        .find(Locator::Css("#bouts tbody a"))
        .await
        .unwrap()
        .attr("href")
        .await
        .unwrap()
        .unwrap();
    assert!(link.starts_with("/replay/web-test/"), "{link}");
    let (status, body) = http_get(&http, &link);
    assert!(status.contains("200"), "{status}");
    assert!(body.starts_with(b"\x89MCAP0\r\n"), "an MCAP file");

    let png = browser.screenshot().await.unwrap();
    let shot = Path::new(env!("CARGO_TARGET_TMPDIR")).join("league-standings.png");
    std::fs::write(&shot, &png).unwrap();
    assert!(png.starts_with(b"\x89PNG"), "a PNG screenshot");
    eprintln!("screenshot: {}", shot.display());
    browser.close().await.unwrap();
    drop((actor, driver, server));
}
