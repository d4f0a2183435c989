//! Pick and push cycle times of the default UR10 tabletop cell over the workspace.
//!
//! `cargo run -p dispick-robot --example cycle_times`

use dispick_robot::{MotionTimeModel, Result, UrMotionModel};
use nalgebra::Point3;

fn main() -> Result<()> {
    let cell = UrMotionModel::ur10_tabletop()?;
    println!("home joints (rad): {:?}", cell.home_joints());
    println!("drop joints (rad): {:?}", cell.drop_joints());
    let g = cell.grasp_from_world(&Point3::new(0.0, 0.0, 0.02), 0.0)?;
    let c = cell.pick_cycle(&g)?;
    println!("pick at the workspace centre: {:.3} s", c.total_s);
    for s in &c.steps {
        println!("  {:<14} {:.3} s", format!("{:?}", s.kind), s.seconds);
    }
    println!("pick seconds over the 0.5 m workspace (world x across, y down), yaw 0.5 rad:");
    let mut sum = 0.0;
    let mut n = 0;
    for j in 0..5 {
        let y = 0.25 - 0.125 * j as f64;
        let row: Vec<String> = (0..5)
            .map(|i| {
                let x = -0.25 + 0.125 * i as f64;
                let t = cell
                    .grasp_from_world(&Point3::new(x, y, 0.02), 0.5)
                    .and_then(|g| cell.pick_seconds(&g));
                match t {
                    Ok(t) => {
                        sum += t;
                        n += 1;
                        format!("{t:6.2}")
                    }
                    Err(e) => format!("err: {e}"),
                }
            })
            .collect();
        println!("  y={y:+.3}: {}", row.join(" "));
    }
    let mean = sum / n as f64;
    println!(
        "mean pick {mean:.2} s, i.e. at most {:.0} picks per hour of pure robot time",
        3600.0 / mean
    );
    let p = cell.push_from_world(
        &Point3::new(-0.05, 0.0, 0.01),
        &Point3::new(0.07, 0.03, 0.01),
    )?;
    let c = cell.push_cycle(&p)?;
    println!("push of {:.3} m: {:.3} s", p.length_m(), c.total_s);
    Ok(())
}
