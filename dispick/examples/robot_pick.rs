//! From a frame to robot motion: a UR10 with a camera 0.6 m above the table in front of it
//! (eye-to-hand), a decision on a synthetic frame (or on the frame folder given as the first
//! argument), and the grasp as a base-frame TCP pose, the closest IK solution to the current
//! joints and the motion time.
//!
//! `cargo run --release -p dispick --example robot_pick [-- path/to/scene]`

use dispick::core::*;
use dispick::robot::{CameraMount, DEFAULT_JOINTS, RobotCell, ur_model};
use dispick::robot_kinematics::top_down_rotation;
use dispick::{Picker, Variant};
use nalgebra::{Isometry3, Translation3};

fn synthetic() -> Result<RgbdFrame> {
    let (w, h) = (160u32, 120u32);
    let k = CameraIntrinsics::new(150.0, 150.0, 79.5, 59.5, w, h)?;
    let mut z = vec![0.6f32; (w * h) as usize];
    for v in 40..80 {
        for u in 60..84 {
            z[(v * w + u) as usize] = 0.55;
        }
    }
    let rgb = RgbImage::from_fn(w, h, |u, v| image::Rgb([(u * 3) as u8, (v * 2) as u8, 90]));
    RgbdFrame::new(rgb, DepthImage::from_metres(w, h, z)?, k)
}

fn main() -> std::result::Result<(), Box<dyn std::error::Error>> {
    let frame = match std::env::args().nth(1) {
        Some(dir) => RgbdFrame::load_dir(dir)?,
        None => synthetic()?,
    };
    // The camera 0.8 m in front of the base, 0.6 m above the table, looking straight down:
    // image +u along base +x, +v along base −y. Replace by your hand-eye calibration, or use
    // `CameraMount::ToFlange` for a camera on the wrist.
    let mount = CameraMount::ToBase(Isometry3::from_parts(
        Translation3::new(0.8, 0.0, 0.6),
        top_down_rotation(0.0),
    ));
    let ur10 = ur_model("ur10").ok_or("no UR10 model")?;
    let cell = RobotCell::new("ur10", ur10, 0.2, mount, DEFAULT_JOINTS)?;
    let mut picker = Picker::variant(Variant::DisperseGrasp, 0)?;
    picker.set_auto_workspace(Some(WorkspaceDetectParams::default()));
    picker.set_robot(Some(cell));
    let (decision, trace) = picker.decide_traced(&frame)?;
    println!("decision: {} ({:?})", decision.kind(), trace.reason);
    if let Some(r) = &trace.robot {
        let t = &r.tcp_base;
        println!(
            "TCP in base: ({:.3}, {:.3}, {:.3}) m, reachable: {}",
            t[0][3], t[1][3], t[2][3], r.reachable
        );
        if let (Some(q), Some(s)) = (r.joints, r.motion_s) {
            println!("joints (rad): {q:.3?}\nmotion from the current joints: {s:.2} s");
        } else {
            println!("unreachable: {}", r.reason.as_deref().unwrap_or("?"));
        }
    }
    for w in &trace.warnings {
        println!("warning [{}]: {}", w.code, w.message);
    }
    Ok(())
}
