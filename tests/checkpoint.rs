//! The checkpoint file: a simulation's state and its outputs' state, written and read back, and
//! a run resumed from it.

use mps::io::case::{Case, Overrides};
use mps::run::checkpoint::{OutputState, decode, encode};
use mps::run::state::VERSION;
use mps::run::{RunOptions, Simulation};

/// A checkpoint reads back to the same state, and a truncated, foreign or other-version file
/// or a state that does not fit its case is refused with a one-line reason.
#[test]
fn round_trip_and_truncation() {
    let mut c = Case::load("wedge-constant-velocity").unwrap();
    c.apply(&Overrides {
        l0: Some(0.025),
        dt: None,
        end_time: None,
    })
    .unwrap();
    let mut sim = Simulation::new(c);
    for _ in 0..3 {
        sim.step().unwrap();
    }
    let out = OutputState {
        frames: vec![(0.0, "frame_00000.vtu".into())],
        next_frame: 0.02,
        series_rows: 3,
    };
    let bytes = encode(&sim.state(), &out);
    let (state, out2) = decode(&bytes).unwrap();
    assert_eq!(out, out2);
    let back = Simulation::from_state(state).unwrap();
    assert_eq!(encode(&back.state(), &out2), bytes);
    for cut in [0, 7, 8, 100, bytes.len() / 2, bytes.len() - 1] {
        assert!(decode(&bytes[..cut]).is_err());
    }
    // A checkpoint of an earlier format is named as such, not read wrongly.
    for (k, m) in [b"MPSCKPT1", b"MPSCKPT2"].iter().enumerate() {
        let mut old = bytes.clone();
        old[..8].copy_from_slice(*m);
        let err = decode(&old).err().unwrap();
        assert!(
            err.contains("earlier version") && err.contains(&format!("format {}", k + 1)),
            "{err}"
        );
    }
    let mut state = sim.state();
    state.version = VERSION + 1;
    let err = decode(&encode(&state, &out)).err().unwrap();
    assert!(err.contains("newer version"), "{err}");
    // A state that does not fit its case is refused, not taken up.
    let mut state = sim.state();
    state.particles.p.pop();
    let err = Simulation::from_state(state).err().unwrap();
    assert!(
        err.contains("corrupt") && err.contains("particles"),
        "{err}"
    );
    let mut foreign = bytes.clone();
    foreign[..8].copy_from_slice(b"PK\x03\x04zip!");
    assert!(decode(&foreign).err().unwrap().contains("not a checkpoint"));
}

/// A run resumed from a checkpoint inside the load windows reports the same `loads` in
/// `summary.json` as the uninterrupted run, with the same `series.csv`, `profiles.csv` and
/// `pressure_map.csv`.
#[test]
fn a_resumed_run_reports_the_same_loads() {
    let case = || {
        let mut c = Case::load("wedge-constant-velocity").unwrap();
        c.output.frames = false;
        c.time.end = 0.045;
        c.apply(&Overrides {
            l0: Some(0.02),
            dt: None,
            end_time: None,
        })
        .unwrap();
        c
    };
    let root = std::env::temp_dir().join(format!("mps-checkpoint-loads-{}", std::process::id()));
    let opts = |name: &str, every: u64| RunOptions {
        out: root.join(name),
        checkpoint_every: every,
        force: true,
        ..Default::default()
    };
    let whole = Simulation::new(case()).run(&opts("whole", 0)).unwrap();
    // One checkpoint, two thirds of the way: inside the windows (entry is at 6.4 ms of 45).
    let every = 2 * whole.steps / 3;
    let first = opts("resumed", every);
    Simulation::new(case()).run(&first).unwrap();
    let t_checkpoint = mps::run::checkpoint::read(&first.out).unwrap().0.t;
    let (sim, resumed) = Simulation::resume(&first).unwrap();
    let tau = t_checkpoint - sim.t_entry().unwrap();
    assert!(
        tau > 0.005 && tau < 0.035,
        "checkpoint at {tau} s after entry"
    );
    assert_eq!(resumed.steps, whole.steps);
    let read =
        |name: &str, file: &str| std::fs::read_to_string(root.join(name).join(file)).unwrap();
    assert_eq!(read("whole", "series.csv"), read("resumed", "series.csv"));
    // The outline pressures, taken before and after the checkpoint, are the same too.
    for file in ["profiles.csv", "pressure_map.csv"] {
        assert_eq!(read("whole", file), read("resumed", file), "{file}");
    }
    assert!(read("whole", "pressure_map.csv").lines().count() > 100);
    let loads = |name: &str| {
        let v: serde_json::Value = serde_json::from_str(&read(name, "summary.json")).unwrap();
        v["loads"].clone()
    };
    assert_eq!(loads("whole"), loads("resumed"));
    assert_eq!(whole.loads, resumed.loads);
    assert_eq!(whole.loads.len(), 5);
    assert!(
        whole
            .loads
            .iter()
            .all(|l| l.roughness.is_some() && l.complete)
    );
    let _ = std::fs::remove_dir_all(&root);
}
