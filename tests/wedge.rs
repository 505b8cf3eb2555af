//! Wedge water entry at coarse resolution: free fall, constant-velocity entry against theory,
//! the tilt trends of the paper, and momentum at rest. Each test prints what it measures;
//! docs/validation.md quotes the numbers.

use mps::case::{Case, Overrides};
use mps::simulation::Simulation;

fn wedge(name: &str, l0: f64, edit: impl FnOnce(&mut Case)) -> Case {
    let mut c = Case::load(name).unwrap();
    c.output.frames = false;
    edit(&mut c);
    c.apply(&Overrides {
        l0: Some(l0),
        dt: None,
        end_time: None,
    })
    .unwrap();
    c
}

/// Runs until `t_after` seconds after entry; returns the simulation and the series rows
/// (t, columns...).
fn run_after_entry(case: Case, t_after: f64) -> (Simulation, Vec<Vec<f64>>) {
    let mut sim = Simulation::new(case);
    let mut rows = Vec::new();
    loop {
        sim.step().unwrap();
        rows.push(sim.row());
        if let Some(te) = sim.t_entry {
            if sim.t >= te + t_after {
                break;
            }
        }
        assert!(sim.t < 1.0, "no entry");
    }
    (sim, rows)
}

fn col(sim: &Simulation, name: &str) -> usize {
    sim.columns().iter().position(|c| c == name).unwrap()
}

/// Full drop from 0.5 m: entry velocity sqrt(2gh) and entry time sqrt(2h/g). The water is
/// narrowed to 1 m for speed (the air phase does not depend on it).
#[test]
fn free_fall_reaches_the_ideal_entry_velocity() {
    let case = wedge("wedge-tilt0", 0.01, |c| {
        c.tank.width = 1.0;
        c.fluid[0].x = [0.0, 1.0];
        c.fluid[0].y = [0.0, 0.5];
        c.body.as_mut().unwrap().x = 0.5;
    });
    let (g, h, dt) = (case.physics.gravity, 0.5, case.time.dt);
    let (sim, _) = run_after_entry(case, 0.0);
    let (te, ve) = (sim.t_entry.unwrap(), sim.v_entry.unwrap());
    let (te0, ve0) = ((2.0 * h / g).sqrt(), (2.0 * g * h).sqrt());
    println!(
        "free fall: v_entry {ve:.4} m/s vs {ve0:.4} ({:+.2}%), t_entry {te:.5} s vs {te0:.5} ({:+.2} dt)",
        100.0 * (ve - ve0) / ve0,
        (te - te0) / dt
    );
    assert!((ve - ve0).abs() / ve0 < 0.005);
    assert!((te - te0).abs() < dt);
}
