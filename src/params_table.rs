/*!
The parameter tables as `particle_sim params` prints them: aligned text for a terminal, or the
Markdown tables README.md holds (`tests/cli.rs` keeps README's the same as this output, so
the page cannot drift from the registry).
*/

use crate::params::{Preset, SimParams, PARAMS};
use crate::registry::Spec;
use crate::ros::params::settings::{self, SETTINGS};

/// The presets whose values the tables show, in their columns' order (the node's first).
const COLUMNS: [(&str, Preset); 3] = [("pile", Preset::Pile), ("default", Preset::Default), ("cuda-sample", Preset::CudaSample)];

/// Each of [`COLUMNS`]' parameters, once for a whole table.
fn presets() -> Vec<SimParams> {
    COLUMNS.iter().map(|(_, p)| p.params()).collect()
}

/// A parameter's value in each of `presets`, as text.
fn values(presets: &[SimParams], name: &str) -> Vec<String> {
    presets.iter().map(|p| p.get(name).map(|v| v.to_string()).unwrap_or_default()).collect()
}

/// The parameter table, as `particle_sim params` prints it: the model's rows with each preset's
/// values, then the node settings' with their defaults.
pub fn params_table() -> String {
    let all = presets();
    let mut out = format!("{:<18} {:<7}", "name", "unit");
    COLUMNS.iter().for_each(|(title, _)| out += &format!(" {title:<22}"));
    out += " description\n";
    for s in PARAMS {
        out += &format!("{:<18} {:<7}", s.name, s.unit);
        values(&all, s.name).iter().for_each(|v| out += &format!(" {v:<22}"));
        out += &format!(" {} ({})\n", s.description, s.constraints());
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

/// The tables as README.md holds them: the model's parameters with each preset's values, then
/// the node's settings with their defaults; each row its name, unit, values, what it does and
/// what it takes.
pub fn params_markdown() -> String {
    let cell = |s: &str| if s.is_empty() { String::new() } else { format!("`{s}`") };
    let (all, titles): (_, Vec<&str>) = (presets(), COLUMNS.iter().map(|(t, _)| *t).collect());
    let mut out =
        format!("| parameter | unit | {} | what it does (what it takes) |\n|{}\n", titles.join(" | "), " --- |".repeat(3 + titles.len()));
    for s in PARAMS {
        let what = format!("{} ({})", s.description, s.constraints());
        let shown: Vec<String> = values(&all, s.name).iter().map(|v| cell(v)).collect();
        out += &format!("| `{}` | {} | {} | {} |\n", s.name, s.unit, shown.join(" | "), what);
    }
    out += "\n| node setting | unit | default | what it does (what it takes) |\n| --- | --- | --- | --- |\n";
    for s in SETTINGS {
        let what = format!("{} ({})", s.description, s.constraints());
        out += &format!("| `{}` | {} | {} | {} |\n", s.name, s.unit, cell(&settings::default_text(s.name)), what.replace('|', "\\|"));
    }
    out
}
