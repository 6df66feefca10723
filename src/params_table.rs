/*!
The parameter tables as `particle_sim params` prints them: aligned text for a terminal, or the
Markdown tables README.md holds (`tests/cli.rs` keeps README's the same as this output, so
the page cannot drift from the registry).
*/

use crate::params::{Preset, SimParams, PARAMS};
use crate::registry::Spec;
use crate::ros::params::settings::{self, SETTINGS};

/// The parameter table, as `particle_sim params` prints it: the model's rows with both presets'
/// values, then the node settings' with their defaults.
pub fn params_table() -> String {
    let (d, c) = (Preset::Default.params(), Preset::CudaSample.params());
    let show = |p: &SimParams, name| p.get(name).map(|v| v.to_string()).unwrap_or_default();
    let mut out = format!("{:<18} {:<7} {:<22} {:<22} {}\n", "name", "unit", "default", "cuda-sample", "description");
    for s in PARAMS {
        let (a, b) = (show(&d, s.name), show(&c, s.name));
        out += &format!("{:<18} {:<7} {:<22} {:<22} {} ({})\n", s.name, s.unit, a, b, s.description, s.constraints());
    }
    // Columns as wide as their longest entry, so that every row lines up.
    let default = |s: &Spec| format!("{:?}", settings::default_text(s.name));
    let width =
        |f: &dyn Fn(&Spec) -> String, title: &str| SETTINGS.iter().map(f).chain([title.to_string()]).map(|x| x.len()).max().unwrap_or(0);
    let (wn, wu, wd) = (width(&|s| s.name.into(), "name"), width(&|s| s.unit.into(), "unit"), width(&default, "default"));
    out += &format!(
        "\nnode settings (ROS parameters of `run`; on the command line --NAME with - for _)\n{:<wn$} {:<wu$} {:<wd$} {}\n",
        "name", "unit", "default", "description"
    );
    for s in SETTINGS {
        out += &format!("{:<wn$} {:<wu$} {:<wd$} {} ({})\n", s.name, s.unit, default(s), s.description, s.constraints());
    }
    out
}

/// The tables as README.md holds them: the model's parameters with both presets' values, then
/// the node's settings with their defaults; each row its name, unit, values, what it does and
/// what it takes.
pub fn params_markdown() -> String {
    let (d, c) = (Preset::Default.params(), Preset::CudaSample.params());
    let show = |p: &SimParams, name| p.get(name).map(|v| v.to_string()).unwrap_or_default();
    let cell = |s: &str| if s.is_empty() { String::new() } else { format!("`{s}`") };
    let mut out =
        String::from("| parameter | unit | default | cuda-sample | what it does (what it takes) |\n| --- | --- | --- | --- | --- |\n");
    for s in PARAMS {
        let what = format!("{} ({})", s.description, s.constraints());
        out += &format!("| `{}` | {} | {} | {} | {} |\n", s.name, s.unit, cell(&show(&d, s.name)), cell(&show(&c, s.name)), what);
    }
    out += "\n| node setting | unit | default | what it does (what it takes) |\n| --- | --- | --- | --- |\n";
    for s in SETTINGS {
        let what = format!("{} ({})", s.description, s.constraints());
        out += &format!("| `{}` | {} | {} | {} |\n", s.name, s.unit, cell(&settings::default_text(s.name)), what.replace('|', "\\|"));
    }
    out
}
