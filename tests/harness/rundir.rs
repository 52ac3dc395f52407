//! The learner's run folder read from outside, process memory from
//! `/proc`, and iceoryx2 leftovers of a prefix.

use crate::common::read_json;
use serde_json::Value;
use std::path::PathBuf;
use striker_proto::transport::Iceoryx2Config;
use striker_proto::transport::iceoryx2::{dead_node_count, resource_files};

/// A learner's `--run-dir`.
#[derive(Clone, Debug)]
pub struct RunDir {
    pub path: PathBuf,
}

impl RunDir {
    pub fn new(path: impl Into<PathBuf>) -> Self {
        RunDir { path: path.into() }
    }

    pub fn status_path(&self) -> PathBuf {
        self.path.join("status.json")
    }

    pub fn report_path(&self) -> PathBuf {
        self.path.join("report.json")
    }

    pub fn checkpoint_path(&self) -> PathBuf {
        self.path.join("checkpoints").join("latest.safetensors")
    }

    /// The learner's last `status.json` (a `StatusReport`); `None` while
    /// missing.
    pub fn status(&self) -> Option<Value> {
        read_json(&self.status_path())
    }

    /// The final `report.json`.
    pub fn report(&self) -> Option<Value> {
        read_json(&self.report_path())
    }

    /// Every complete line of `updates.jsonl` (one `UpdateReport` per
    /// update, appended across resumes).
    pub fn updates(&self) -> Vec<Value> {
        let text = std::fs::read_to_string(self.path.join("updates.jsonl")).unwrap_or_default();
        text.lines()
            .map_while(|l| serde_json::from_str(l).ok())
            .collect()
    }

    /// A metadata entry of the checkpoint (`learner.version`,
    /// `learner.run_id`, `learner.counters`, …); `None` without one.
    pub fn checkpoint_metadata(&self, key: &str) -> Option<String> {
        let ck = striker_nn::Checkpoint::load(self.checkpoint_path()).ok()?;
        ck.metadata(key).map(str::to_string)
    }

    /// The policy version the checkpoint holds.
    pub fn checkpoint_version(&self) -> Option<u64> {
        self.checkpoint_metadata("learner.version")?.parse().ok()
    }
}

/// Resident memory of process `pid` (`VmRSS` of `/proc/PID/status`), bytes;
/// `None` once it is gone.
pub fn rss_bytes(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// After every process of `prefix` is gone: no node of the prefix is
/// listed dead and no shared-memory segment, state file or socket of it
/// is left.
pub fn assert_no_stale_shm(prefix: &str) {
    let config = Iceoryx2Config {
        prefix: prefix.to_string(),
        ..Iceoryx2Config::default()
    };
    let dead = dead_node_count(&config).expect("listing the prefix's iceoryx2 nodes");
    let files = resource_files(&config);
    assert!(
        dead == 0 && files.is_empty(),
        "iceoryx2 prefix {prefix:?}: {dead} dead node(s), {} file(s) left: {files:#?}",
        files.len()
    );
}
