//! The angle of repose of heaps left by a lifted tube (`common/repose.rs`, on a rough floor):
//! the materials' angles within what experiments report, and a collapsed column steeper,
//! taller and narrower as friction rises, by 3° or more at each step. `bench/src/repose.rs`
//! draws the profiles (docs/repose.svg).

#[path = "common/repose.rs"]
mod repose;
use repose::{collapsed_column, run, Column, Heap};

/// The heap of a material's column of `particles` in a tube of `tube_radius` lifted at `lift`.
pub fn material_heap(material: &'static str) -> Heap {
    run(&Column { material, overrides: Vec::new(), radius: 0.02, tube_radius: 0.25, particles: 2000, lift_speed: 0.2 })
}

#[test]
fn heaps_stand_at_the_angles_experiments_report() {
    // Experiments: glass beads 20-28 degrees, dry sand 28-38.
    for (material, lo, hi) in [("glass_beads", 20.0, 28.0), ("dry_sand", 28.0, 38.0)] {
        let h = material_heap(material);
        eprintln!("{material}: angle {:.1} height {:.3} width {:.3}", h.angle, h.height, h.width);
        assert!((lo..=hi).contains(&h.angle), "{material}: {:.1} degrees, not within [{lo}, {hi}]", h.angle);
    }
}

#[test]
fn a_collapsed_column_is_steeper_taller_and_narrower_as_friction_rises() {
    let heaps: Vec<Heap> = [0.1, 0.3, 0.6]
        .iter()
        .map(|&mu| {
            let h = run(&collapsed_column(mu));
            eprintln!("mu {mu}: angle {:.1} height {:.3} width {:.3}", h.angle, h.height, h.width);
            h
        })
        .collect();
    for w in heaps.windows(2) {
        assert!(w[1].angle > w[0].angle && w[1].height > w[0].height && w[1].width < w[0].width, "{:?} then {:?}", w[0], w[1]);
        assert!(w[1].angle - w[0].angle >= 3.0, "{:.1} -> {:.1} degrees", w[0].angle, w[1].angle);
    }
}
