//! MCAP recordings: two G1s written with `Recorder`, read back with the
//! Rust `mcap` reader and the Python checker, summarised, and bad files
//! rejected with errors that name them.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use striker_sim::record::{
    FRAME_TRANSFORMS, LOG, RecordError, Recorder, RecorderConfig, RobotVisual, SCENE_UPDATE,
    STEP_METRICS, summarize,
};
use striker_sim::robot::{Kinematics, RobotModel, RobotPose, Shape, g1};

const DT: f64 = 0.02;

fn robots() -> Vec<RobotVisual> {
    RobotVisual::bout_pair().to_vec()
}

/// Link poses of both robots at frame `i`: red walks +x, blue faces it.
fn poses(model: &RobotModel, fk: &Kinematics, i: usize) -> Vec<Vec<Isometry3<f64>>> {
    let (z, q) = model.keyframe("home").expect("home keyframe");
    let x = 0.01 * i as f64;
    let red = RobotPose {
        root_pos: Vector3::new(-1.0 + x, 0.0, z),
        root_quat: UnitQuaternion::identity(),
        joints: q.clone(),
    };
    let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI);
    let blue = RobotPose {
        root_pos: Vector3::new(1.0, 0.0, z),
        root_quat: yaw,
        joints: q,
    };
    vec![fk.forward(&red), fk.forward(&blue)]
}

/// Writes `frames` frames, a metrics message per frame and an event every
/// `event_every` frames.
fn record(path: &Path, frames: usize, event_every: usize, config: RecorderConfig) -> RobotModel {
    let model = g1();
    let fk = Kinematics::new(&model);
    let mut rec = Recorder::create_with_config(path, &model, &robots(), config).expect("create");
    for i in 0..frames {
        let t = i as f64 * DT;
        let p = poses(&model, &fk, i);
        rec.write_frame(t, &[&p[0], &p[1]]).expect("frame");
        let metrics = json!({"step": i, "reward": i as f64 * 0.5, "red": {"dist": 2.0 - 0.01 * i as f64}, "contacts": [], "ok": true});
        rec.write_metrics(t, &metrics).expect("metrics");
        if i % event_every == 0 {
            rec.write_event(t, &format!("event {i}")).expect("event");
        }
    }
    rec.finish().expect("finish");
    model
}

struct Read {
    topic: String,
    schema: String,
    encoding: String,
    log_time: u64,
    publish_time: u64,
    json: Value,
}

fn read_all(path: &Path) -> Vec<Read> {
    let bytes = std::fs::read(path).expect("read");
    mcap::MessageStream::new(&bytes)
        .expect("stream")
        .map(|m| {
            let m = m.expect("message");
            Read {
                topic: m.channel.topic.clone(),
                schema: m
                    .channel
                    .schema
                    .as_ref()
                    .map(|s| s.name.clone())
                    .unwrap_or_default(),
                encoding: m.channel.message_encoding.clone(),
                log_time: m.log_time,
                publish_time: m.publish_time,
                json: serde_json::from_slice(&m.data).expect("JSON body"),
            }
        })
        .collect()
}

fn ns_of(time: &Value) -> u64 {
    time["sec"].as_u64().expect("sec") * 1_000_000_000 + time["nsec"].as_u64().expect("nsec")
}

#[test]
fn two_g1s_read_back_with_counts_schemas_and_fields() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("bout.mcap");
    let frames = 10;
    let model = record(&path, frames, 5, RecorderConfig::default());
    let nl = model.links.len();
    let msgs = read_all(&path);

    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    let mut last: BTreeMap<&str, u64> = BTreeMap::new();
    for m in &msgs {
        *counts.entry(&m.topic).or_default() += 1;
        assert_eq!(m.encoding, "json");
        assert_eq!(m.log_time, m.publish_time);
        let prev = last.insert(&m.topic, m.log_time).unwrap_or(0);
        assert!(m.log_time >= prev, "{} times not monotonic", m.topic);
        let want = match m.topic.as_str() {
            "/tf" => FRAME_TRANSFORMS,
            "/scene" => SCENE_UPDATE,
            "/metrics" => STEP_METRICS,
            "/events" => LOG,
            t => panic!("unexpected topic {t}"),
        };
        assert_eq!(m.schema, want);
    }
    let expect = BTreeMap::from([
        ("/events", 2),
        ("/metrics", frames),
        ("/scene", 1),
        ("/tf", frames),
    ]);
    assert_eq!(counts, expect);

    // /tf: world -> {robot}/{link}; red's pelvis moves 1 cm per frame.
    let fk = Kinematics::new(&model);
    let tfs: Vec<&Read> = msgs.iter().filter(|m| m.topic == "/tf").collect();
    for (i, m) in tfs.iter().enumerate() {
        let ts = m.json["transforms"].as_array().expect("transforms");
        assert_eq!(ts.len(), 2 * nl);
        assert_eq!(ts[0]["parent_frame_id"], "world");
        assert_eq!(
            ts[0]["child_frame_id"],
            format!("red/{}", model.links[0].name)
        );
        assert_eq!(
            ts[nl]["child_frame_id"],
            format!("blue/{}", model.links[0].name)
        );
        assert_eq!(ns_of(&ts[0]["timestamp"]), m.log_time);
        let want = poses(&model, &fk, i)[0][0].translation.vector;
        let got = &ts[0]["translation"];
        for (k, axis) in ["x", "y", "z"].iter().enumerate() {
            assert!((got[axis].as_f64().expect("number") - want[k]).abs() < 1e-12);
        }
        let q = &ts[nl]["rotation"];
        let norm: f64 = ["x", "y", "z", "w"]
            .iter()
            .map(|a| q[a].as_f64().unwrap().powi(2))
            .sum();
        assert!((norm - 1.0).abs() < 1e-9);
    }

    // /scene: ground + one frame-locked entity per robot link.
    let scene = &msgs
        .iter()
        .find(|m| m.topic == "/scene")
        .expect("scene")
        .json;
    let entities = scene["entities"].as_array().expect("entities");
    assert_eq!(entities.len(), 2 * nl + 1);
    assert_eq!(entities[0]["id"], "ground");
    assert_eq!(entities[0]["cubes"].as_array().unwrap().len(), 1);
    let capsules: usize = model
        .links
        .iter()
        .flat_map(|l| &l.geoms)
        .filter(|g| matches!(g.shape, Shape::Capsule { .. }))
        .count();
    let cylinders: usize = entities
        .iter()
        .map(|e| e["cylinders"].as_array().unwrap().len())
        .sum();
    assert_eq!(
        cylinders,
        2 * capsules,
        "one cylinder per capsule per robot"
    );
    for e in &entities[1..] {
        assert_eq!(e["frame_locked"], true);
        assert_eq!(e["id"], e["frame_id"]);
        assert_eq!(e["lifetime"], json!({"sec": 0, "nsec": 0}));
        let name = e["frame_id"].as_str().unwrap();
        assert!(
            name.starts_with("red/") || name.starts_with("blue/"),
            "{name}"
        );
    }
    let red_color = &entities[1..]
        .iter()
        .find(|e| !e["spheres"].as_array().unwrap().is_empty())
        .unwrap()["spheres"][0]["color"];
    assert!((red_color["r"].as_f64().unwrap() - robots()[0].color[0] as f64).abs() < 1e-6);

    // /events: foxglove.Log at INFO.
    let ev = &msgs.iter().find(|m| m.topic == "/events").unwrap().json;
    assert_eq!(ev["message"], "event 0");
    assert_eq!(ev["level"], 2);
}

#[test]
fn scene_is_resent_every_refresh_period() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("refresh.mcap");
    let config = RecorderConfig {
        scene_refresh_s: 0.05,
        ..Default::default()
    };
    record(&path, 10, 100, config);
    // Frames at 0, 20, .., 180 ms: scenes at 0, 60, 120, 180 ms.
    let times: Vec<u64> = read_all(&path)
        .iter()
        .filter(|m| m.topic == "/scene")
        .map(|m| m.log_time / 1_000_000)
        .collect();
    assert_eq!(times, [0, 60, 120, 180]);
}

#[test]
fn summarize_reports_channels_robots_metrics_and_events() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("bout.mcap");
    let frames = 25;
    record(&path, frames, 1, RecorderConfig::default());
    let s = summarize(&path).expect("summarize");
    assert_eq!(s.frames, frames as u64);
    assert_eq!(s.robots, ["red", "blue"]);
    assert!((s.duration_s - 24.0 * DT).abs() < 1e-9);
    let topics: Vec<(&str, &str, u64)> = s
        .channels
        .iter()
        .map(|c| (c.topic.as_str(), c.schema.as_str(), c.messages))
        .collect();
    assert!(topics.contains(&("/tf", FRAME_TRANSFORMS, 25)));
    assert!(topics.contains(&("/scene", SCENE_UPDATE, 1)));
    assert!(topics.contains(&("/metrics", STEP_METRICS, 25)));
    assert!(topics.contains(&("/events", LOG, 25)));
    let m = s.metrics.as_ref().expect("metrics");
    assert_eq!(m.last["step"], 24);
    let reward = &m.fields["reward"];
    assert_eq!((reward.count, reward.min, reward.max), (25, 0.0, 12.0));
    assert!((reward.mean - 6.0).abs() < 1e-12);
    assert!((m.fields["red.dist"].min - 1.76).abs() < 1e-12);
    assert!(!m.fields.contains_key("ok") && !m.fields.contains_key("contacts"));
    assert_eq!(s.events_total, 25);
    assert_eq!(s.events.len(), striker_sim::record::MAX_EVENTS);
    assert_eq!(s.events[3].text, "event 3");
    assert!((s.events[3].time_s - 3.0 * DT).abs() < 1e-9);
    let text = s.to_string();
    assert!(
        text.contains("foxglove.SceneUpdate") && text.contains("red, blue"),
        "{text}"
    );
    serde_json::to_string(&s).expect("summary serialises");
}

#[test]
fn bad_files_give_errors_naming_the_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let good = dir.path().join("good.mcap");
    record(&good, 10, 5, RecorderConfig::default());
    let bytes = std::fs::read(&good).expect("read");

    let mut cases: Vec<(&str, Vec<u8>)> = vec![
        ("empty.mcap", Vec::new()),
        ("text.mcap", b"this is not an mcap file\n".to_vec()),
        ("truncated.mcap", bytes[..bytes.len() / 2].to_vec()),
        ("no_footer.mcap", bytes[..bytes.len() - 1].to_vec()),
    ];
    let mut flipped = bytes.clone();
    for b in &mut flipped[bytes.len() / 4..bytes.len() / 4 + 16] {
        *b ^= 0x5a;
    }
    cases.push(("corrupt.mcap", flipped));
    for (name, data) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, data).expect("write");
        let err = summarize(&path).expect_err(name);
        assert!(err.to_string().contains(name), "{name}: {err}");
    }
    let missing = dir.path().join("missing.mcap");
    let err = summarize(&missing).expect_err("missing");
    assert!(
        matches!(err, RecordError::Io { .. }) && err.to_string().contains("missing.mcap"),
        "{err}"
    );
}

#[test]
fn bad_input_is_rejected_not_written_as_null() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("bad.mcap");
    let model = g1();
    let fk = Kinematics::new(&model);
    let p = poses(&model, &fk, 0);
    let mut rec = Recorder::create(&path, &model, &robots()).expect("create");
    let e = rec
        .write_frame(0.0, &[&p[0]])
        .expect_err("one robot of two");
    assert!(matches!(e, RecordError::BadFrame { .. }), "{e}");
    let e = rec
        .write_frame(0.0, &[&p[0], &p[1][1..]])
        .expect_err("short robot");
    assert!(e.to_string().contains("robot blue"), "{e}");
    let mut nan = p[0].clone();
    nan[3].translation.vector.y = f64::NAN;
    let e = rec.write_frame(0.0, &[&nan, &p[1]]).expect_err("NaN");
    assert!(
        e.to_string()
            .contains(&format!("red/{}", model.links[3].name)),
        "{e}"
    );
    assert!(rec.write_frame(-1.0, &[&p[0], &p[1]]).is_err());
    assert!(rec.write_event(f64::INFINITY, "x").is_err());
    let e = rec.write_metrics(0.0, &json!([1, 2])).expect_err("array");
    assert!(matches!(e, RecordError::MetricsNotObject { .. }), "{e}");
    rec.finish().expect("finish");

    let dup = vec![robots()[0].clone(), robots()[0].clone()];
    assert!(matches!(
        Recorder::create(&path, &model, &dup),
        Err(RecordError::BadRobots { .. })
    ));
    let nodir = dir.path().join("no/such/dir/x.mcap");
    let e = Recorder::create(&nodir, &model, &robots())
        .err()
        .expect("no dir");
    assert!(
        matches!(e, RecordError::Io { .. }) && e.to_string().contains("x.mcap"),
        "{e}"
    );
}

fn checker() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/python/check_mcap.py")
}

/// Runs `tests/python/check_mcap.py` (official Python `mcap` reader). CI
/// installs `mcap` with pip; locally, `STRIKER_SKIP_PYTHON=1` skips this.
#[test]
fn python_mcap_reader_accepts_recording() {
    if std::env::var("STRIKER_SKIP_PYTHON").as_deref() == Ok("1") {
        eprintln!("STRIKER_SKIP_PYTHON=1: skipping the Python mcap check");
        return;
    }
    let probe = Command::new("python3").args(["-c", "import mcap"]).output();
    match probe {
        Ok(out) if out.status.success() => {}
        other => panic!(
            "python3 with the `mcap` package is needed for this test: run `pip install mcap` \
             (or set STRIKER_SKIP_PYTHON=1 to skip). Probe result: {other:?}"
        ),
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("bout.mcap");
    record(&path, 60, 10, RecorderConfig::default());
    let out = Command::new("python3")
        .arg(checker())
        .arg(&path)
        .args([
            "--expect-topic",
            "/tf",
            "--expect-topic",
            "/scene",
            "--expect-topic",
            "/metrics",
            "--expect-topic",
            "/events",
        ])
        .output()
        .expect("run python3");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "checker failed:\n{stdout}\n{stderr}");
    assert!(
        stdout.contains("check_mcap: OK") && stdout.contains("/tf=60"),
        "{stdout}"
    );

    // And it fails on a truncated file and a missing topic.
    let bytes = std::fs::read(&path).expect("read");
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).expect("write");
    let out = Command::new("python3")
        .arg(checker())
        .arg(&cut)
        .output()
        .expect("run python3");
    assert!(!out.status.success(), "truncated file accepted");
    let out = Command::new("python3")
        .arg(checker())
        .arg(&path)
        .args(["--expect-topic", "/nope"])
        .output()
        .expect("run");
    assert!(!out.status.success(), "missing topic accepted");
}
