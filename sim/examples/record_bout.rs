//! Writes a 2 s MCAP recording of two G1s (red sways and steps towards
//! blue) that Foxglove plays back in 3D, then prints its summary.
//!
//! `cargo run -p striker-sim --example record_bout -- [OUT.mcap]`

use nalgebra::{UnitQuaternion, Vector3};
use striker_sim::record::{Recorder, RobotVisual, summarize};
use striker_sim::robot::{Kinematics, RobotPose, g1};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "bout.mcap".into());
    let path = std::path::Path::new(&out);
    let model = g1();
    let fk = Kinematics::new(&model);
    let (z, q) = model.keyframe("home").ok_or("G1 has no home keyframe")?;
    let robots = RobotVisual::bout_pair();
    let mut rec = Recorder::create(path, &model, &robots)?;
    let facing = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI);
    let (dt, steps) = (0.02, 100);
    for i in 0..steps {
        let t = i as f64 * dt;
        let sway = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.1 * (3.0 * t).sin());
        let red = RobotPose {
            root_pos: Vector3::new(-1.0 + 0.2 * t, 0.0, z),
            root_quat: sway,
            joints: q.clone(),
        };
        let blue = RobotPose {
            root_pos: Vector3::new(1.0, 0.0, z),
            root_quat: facing,
            joints: q.clone(),
        };
        let (r, b) = (fk.forward(&red), fk.forward(&blue));
        rec.write_frame(t, &[&r, &b])?;
        let gap = b[0].translation.vector.x - r[0].translation.vector.x;
        rec.write_metrics(t, &serde_json::json!({ "step": i, "gap_m": gap }))?;
        if i % 50 == 0 {
            rec.write_event(t, &format!("step {i}: gap {gap:.2} m"))?;
        }
    }
    rec.write_event((steps - 1) as f64 * dt, "bout end")?;
    rec.finish()?;
    println!("wrote {out}; open it in Foxglove (3D panel, fixed frame `world`)");
    print!("{}", summarize(path)?);
    Ok(())
}
