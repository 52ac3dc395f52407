//! `striker league serve --http ADDR`: the standings page and its JSON.
//!
//! | path | answer |
//! |---|---|
//! | `/` | the page ([`striker_league::STANDINGS_PAGE`]: plain HTML and JS, polling the JSON every 2 s) |
//! | `/api/standings` | the report: standings, payoff matrix, cycles, progress, the server's counters |
//! | `/api/history` | the rating snapshots (Elo over time) |
//! | `/api/bouts?limit=N` | the newest stored bouts (N ≤ 1000, default 50) |
//! | `/replay/ID.mcap` | bout ID re-simulated into an MCAP replay (Foxglove) |
//!
//! One thread answers, one request at a time; only GET.

use super::league_serve::League;
use anyhow::{Context, Result};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;
use striker_proto::Shutdown;
use tiny_http::{Header, Method, Request, Response, Server};

/// The page's server; stops when dropped or on the shutdown.
pub struct Http {
    server: Arc<Server>,
    thread: Option<JoinHandle<()>>,
    /// The address it listens on.
    pub addr: String,
}

impl Drop for Http {
    fn drop(&mut self) {
        self.server.unblock();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

pub fn serve(addr: &str, league: Arc<League>, shutdown: Shutdown) -> Result<Http> {
    let server = Arc::new(
        Server::http(addr)
            .map_err(|e| anyhow::anyhow!("{e}"))
            .with_context(|| format!("--http {addr}"))?,
    );
    let bound = server
        .server_addr()
        .to_ip()
        .map_or(addr.to_string(), |a| a.to_string());
    let s = server.clone();
    let thread = std::thread::Builder::new()
        .name("league-http".into())
        .spawn(move || {
            while !shutdown.is_triggered() {
                match s.recv_timeout(Duration::from_millis(500)) {
                    Ok(Some(req)) => answer(req, &league),
                    Ok(None) => {}
                    Err(_) => break,
                }
            }
        })?;
    Ok(Http {
        server,
        thread: Some(thread),
        addr: bound,
    })
}

fn header(name: &str, value: &str) -> Header {
    Header::from_bytes(name, value).expect("a valid header")
}

fn json(v: &serde_json::Value) -> Response<std::io::Cursor<Vec<u8>>> {
    Response::from_data(serde_json::to_vec(v).expect("JSON serialises"))
        .with_header(header("Content-Type", "application/json"))
        .with_header(header("Cache-Control", "no-store"))
}

fn error(status: u16, message: String) -> Response<std::io::Cursor<Vec<u8>>> {
    Response::from_string(message)
        .with_status_code(status)
        .with_header(header("Content-Type", "text/plain; charset=utf-8"))
}

fn answer(req: Request, league: &League) {
    let url = req.url().to_string();
    let (path, query) = url.split_once('?').unwrap_or((&url, ""));
    let resp = if *req.method() != Method::Get {
        error(405, "only GET".into())
    } else {
        route(path, query, league).unwrap_or_else(|e| error(500, format!("{e:#}")))
    };
    // A browser that went away is not an error of ours.
    let _ = req.respond(resp);
}

fn route(path: &str, query: &str, league: &League) -> Result<Response<std::io::Cursor<Vec<u8>>>> {
    Ok(match path {
        "/" | "/index.html" => Response::from_string(striker_league::STANDINGS_PAGE)
            .with_header(header("Content-Type", "text/html; charset=utf-8")),
        "/api/standings" => json(&league.standings()?),
        "/api/history" => json(&league.history()?),
        "/api/bouts" => {
            let limit = query
                .split('&')
                .find_map(|kv| kv.strip_prefix("limit="))
                .map_or(Ok(50), str::parse::<usize>);
            match limit {
                Ok(n) if (1..=1000).contains(&n) => json(&league.recent_bouts(n)?),
                _ => error(400, format!("limit in `{query}`: 1 to 1000")),
            }
        }
        p if p.starts_with("/replay/") && p.ends_with(".mcap") => {
            let id =
                percent_encoding::percent_decode_str(&p["/replay/".len()..p.len() - ".mcap".len()])
                    .decode_utf8_lossy()
                    .into_owned();
            replay(&id, league)?
        }
        _ => error(404, format!("no page {path}")),
    })
}

/// Re-simulates bout `id` into a temporary MCAP and sends its bytes.
fn replay(id: &str, league: &League) -> Result<Response<std::io::Cursor<Vec<u8>>>> {
    let (stored, a) = match league.replay_inputs(id) {
        Ok(x) => x,
        Err(e) => return Ok(error(404, format!("{e:#}"))),
    };
    let file = std::env::temp_dir().join(format!("striker-replay-{}.mcap", std::process::id()));
    let played = crate::bouts::Roster::default().play(&a, &stored.actor, Some(&file));
    let bytes = played.and_then(|_| Ok(std::fs::read(&file)?));
    let _ = std::fs::remove_file(&file);
    let bytes = bytes?;
    let name = format!("{}.mcap", id.replace('/', "_"));
    Ok(Response::from_data(bytes)
        .with_header(header("Content-Type", "application/octet-stream"))
        .with_header(header(
            "Content-Disposition",
            &format!("attachment; filename=\"{name}\""),
        )))
}
