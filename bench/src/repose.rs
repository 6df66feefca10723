//! The heaps of the angle-of-repose tests (`core/tests/repose.rs`, the experiment in
//! `core/tests/common/repose.rs`), drawn: each heap's surface profile into an SVG (default
//! docs/repose.svg), its angle, height and width printed. CPU reference.
//!
//!     cargo run --release -p particle_sim_bench --bin repose [-- OUT.svg]

#[path = "../../core/tests/common/repose.rs"]
mod repose;

use repose::{run, Column, Heap};

fn main() {
    let out = std::env::args().nth(1).unwrap_or_else(|| "docs/repose.svg".into());
    let mut heaps: Vec<(String, Heap)> = Vec::new();
    for material in ["glass_beads", "dry_sand"] {
        let c = Column { material, overrides: Vec::new(), radius: 0.02, tube_radius: 0.25, particles: 2000, lift_speed: 0.2 };
        heaps.push((format!("{material}, tube lifted at 0.2 m/s"), run(&c)));
    }
    for mu in [0.1, 0.3, 0.6] {
        heaps.push((format!("collapsed column, friction {mu}"), run(&repose::collapsed_column(mu))));
    }
    for (name, h) in &heaps {
        println!("{name}: angle {:.1} degrees, height {:.3} m, width {:.3} m", h.angle, h.height, h.width);
    }
    let tmp = format!("{out}.tmp");
    std::fs::write(&tmp, svg(&heaps)).expect("write the SVG");
    std::fs::rename(&tmp, &out).expect("rename the SVG");
    println!("profiles: {out}");
}

/// The profiles as polylines: radius (m) across, height (m) up, 1 m = 700 px.
fn svg(heaps: &[(String, Heap)]) -> String {
    let (w, h, s, x0, y0) = (860.0, 360.0, 700.0, 60.0, 300.0);
    let colours = ["#1b9e77", "#d95f02", "#7570b3", "#e7298a", "#66a61e"];
    let mut out = format!(r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">"#);
    out += &format!(
        r#"<rect width="{w}" height="{h}" fill="white"/><line x1="{x0}" y1="{y0}" x2="{}" y2="{y0}" stroke="black"/>"#,
        x0 + 1.1 * s
    );
    out += &format!(r#"<line x1="{x0}" y1="{y0}" x2="{x0}" y2="{}" stroke="black"/>"#, y0 - 0.4 * s);
    for k in 0..=11 {
        let x = x0 + k as f64 * 0.1 * s;
        out += &format!(r#"<text x="{x}" y="{}" text-anchor="middle">{:.1}</text>"#, y0 + 16.0, k as f64 * 0.1);
    }
    for k in 0..=4 {
        let y = y0 - k as f64 * 0.1 * s;
        out += &format!(r#"<text x="{}" y="{}" text-anchor="end">{:.1}</text>"#, x0 - 6.0, y + 4.0, k as f64 * 0.1);
    }
    out += &format!(r#"<text x="{}" y="{}" text-anchor="middle">distance from the axis (m)</text>"#, x0 + 0.55 * s, y0 + 34.0);
    out +=
        &format!(r#"<text x="14" y="{}" transform="rotate(-90 14 {})" text-anchor="middle">height (m)</text>"#, y0 - 0.2 * s, y0 - 0.2 * s);
    for (k, (name, heap)) in heaps.iter().enumerate() {
        let c = colours[k % colours.len()];
        let pts: Vec<String> = heap.profile.iter().map(|(r, z)| format!("{:.1},{:.1}", x0 + *r as f64 * s, y0 - *z as f64 * s)).collect();
        out += &format!(r#"<polyline fill="none" stroke="{c}" stroke-width="2" points="{}"/>"#, pts.join(" "));
        let ly = 24.0 + 18.0 * k as f64;
        out += &format!(r#"<line x1="{}" y1="{ly}" x2="{}" y2="{ly}" stroke="{c}" stroke-width="2"/>"#, x0 + 0.62 * s, x0 + 0.66 * s);
        out += &format!(r#"<text x="{}" y="{}">{name}: {:.1}°</text>"#, x0 + 0.67 * s, ly + 4.0, heap.angle);
    }
    out + "</svg>\n"
}
