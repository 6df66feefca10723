//! The `particle_sim` binary as a user runs it: bad input exits non-zero naming the field, PLY and
//! stats files round-trip, no adapter with `--backend gpu` is a clear error.

use std::process::Command;

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_particle_sim"));
    c.env("RUST_LOG", "warn").env("XDG_RUNTIME_DIR", std::env::temp_dir());
    c
}

fn fails_naming(args: &[&str], needle: &str) {
    let out = bin().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} succeeded");
    assert!(err.contains(needle), "{args:?}: stderr does not name '{needle}':\n{err}");
}

#[test]
fn bad_input_exits_non_zero_with_the_field_named() {
    fn sim<'a>(extra: &[&'a str]) -> Vec<&'a str> {
        [&["simulate", "--backend", "cpu", "--steps", "1", "--particles", "64"], extra].concat()
    }
    fails_naming(&sim(&["--set", "dt=nan"]), "dt");
    fails_naming(&sim(&["--set", "dt=inf"]), "dt");
    fails_naming(&sim(&["--set", "dt=-0.1"]), "dt");
    fails_naming(&sim(&["--set", "particle_radius=-1"]), "particle_radius");
    fails_naming(&sim(&["--set", "world_min=1,1,1", "--set", "world_max=0,0,0"]), "world_min");
    fails_naming(&sim(&["--set", "bogus=1"]), "bogus");
    fails_naming(&sim(&["--set", "gravity=1,2"]), "gravity");
    fails_naming(&sim(&["--load", "/nonexistent/state.ply"]), "/nonexistent/state.ply");
    fails_naming(&sim(&["--config", "/nonexistent/c.yaml"]), "/nonexistent/c.yaml");
    fails_naming(&["simulate", "--backend", "cpu", "--particles", "0"], "particle count");
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.ply");
    std::fs::write(&bad, "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nend_header\n1 2\n3 4\n").unwrap();
    fails_naming(&sim(&["--load", bad.to_str().unwrap()]), "x, y and z");
    let cfg = dir.path().join("c.yaml");
    std::fs::write(&cfg, "dt: 0.001\nstiffness: [1, 2]\n").unwrap();
    fails_naming(&sim(&["--config", cfg.to_str().unwrap()]), "stiffness");
    fails_naming(&["render", "--backend", "cpu", "--particles", "8", "--width", "0", "--out", "/tmp/x.png"], "image width");
    // The node's settings are refused before any DDS traffic starts.
    fails_naming(&["run", "--backend", "cpu", "--publish-rate", "0"], "publish_rate");
    fails_naming(&["run", "--backend", "cpu", "--realtime-factor", "nan"], "realtime_factor");
    fails_naming(&["run", "--backend", "cpu", "--image-rate=-1"], "image_rate");
    fails_naming(&["run", "--backend", "cpu", "--frame-id", "a b"], "frame_id");
    fails_naming(&["run", "--backend", "cpu", "--qos", "fast"], "qos");
    fails_naming(&["run", "--backend", "cpu", "--fields", "xyz"], "fields");
    // ... and so are the same settings given as `--ros-args -p`, and bad ROS arguments.
    let ros = |a: &[&'static str]| [&["run", "--backend", "cpu", "--ros-args"][..], a].concat();
    fails_naming(&ros(&["-p", "publish_rate:=0"]), "publish_rate");
    fails_naming(&ros(&["-p", "qos:=fast"]), "qos");
    fails_naming(&ros(&["-p", "dt:=-1"]), "dt");
    fails_naming(&ros(&["-p", "gravity:=[0,1]"]), "gravity");
    fails_naming(&ros(&["-p", "bogus:=1"]), "bogus");
    fails_naming(&ros(&["-p", "ball_radius:=0"]), "ball_radius");
    fails_naming(&ros(&["--params-file", "p.yaml"]), "--params-file");
    fails_naming(&ros(&["-r", "particles"]), "from:=to");
}

#[test]
fn save_load_and_stats_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let (ply, csv) = (dir.path().join("s.ply"), dir.path().join("s.csv"));
    let out = bin()
        .args(["simulate", "--backend", "cpu", "--preset", "cuda-sample", "--particles", "500", "--steps", "40", "--stats-every", "10"])
        .args(["--save", ply.to_str().unwrap(), "--stats", csv.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], particle_sim::stats::CSV_HEADER);
    assert_eq!(lines.len(), 1 + 5, "rows at steps 0, 10, 20, 30, 40");
    assert!(lines[5].starts_with("40,20,"), "{}", lines[5]);
    let saved = particle_sim::ply::load(&ply).unwrap();
    assert_eq!(saved.len(), 500);
    // --load takes the count from the file; zero steps writes the same state back.
    let again = dir.path().join("t.ply");
    let out = bin()
        .args([
            "simulate",
            "--backend",
            "cpu",
            "--preset",
            "cuda-sample",
            "--steps",
            "0",
            "--load",
            ply.to_str().unwrap(),
            "--save",
            again.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(particle_sim::ply::load(&again).unwrap(), saved);
}

#[test]
fn no_adapter_with_backend_gpu_is_a_clear_error() {
    let out = bin()
        .args(["simulate", "--backend", "gpu", "--steps", "1", "--particles", "64"])
        .env("VK_ICD_FILENAMES", "/nonexistent.json")
        .env("VK_DRIVER_FILES", "/nonexistent.json")
        .env("WGPU_BACKEND", "vulkan")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("no GPU adapter"), "{err}");
    // auto falls back to the CPU, saying so (at info: a machine without a GPU is a normal one).
    let out = bin()
        .args(["simulate", "--backend", "auto", "--steps", "1", "--particles", "64"])
        .env("VK_ICD_FILENAMES", "/nonexistent.json")
        .env("VK_DRIVER_FILES", "/nonexistent.json")
        .env("WGPU_BACKEND", "vulkan")
        .env("RUST_LOG", "info")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("CPU backend"));
}

#[test]
fn auto_prefers_the_cpu_to_a_software_adapter() {
    let ctx = particle_sim::gpu::context::GpuContext::new(None).expect("an adapter (lavapipe in CI)");
    let software = ctx.info.device_type == wgpu::DeviceType::Cpu;
    drop(ctx);
    let out = bin().args(["simulate", "--backend", "auto", "--steps", "1", "--particles", "64"]).env("RUST_LOG", "info").output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert_eq!(err.contains("on cpu ("), software, "{err}");
}

#[test]
fn bench_tuning_is_explicit_and_a_bad_one_is_refused() {
    let bench = |extra: &[&str]| {
        let mut args = vec!["bench", "--backend", "gpu", "--particles", "256", "--steps", "2", "--warmup", "0", "--json"];
        args.extend_from_slice(extra);
        bin().args(args).output().unwrap()
    };
    // A stray variable of the old knobs changes nothing: the library reads no environment.
    let out = bin()
        .env("PARTICLE_SIM_COLLIDE", "slabs")
        .env("PARTICLE_SIM_REFIT_STEPS", "7")
        .args(["bench", "--backend", "gpu", "--particles", "256", "--steps", "2", "--warmup", "0", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["tuning"]["threads"], serde_json::Value::Null, "{r}");
    assert_eq!(r["refit_steps"], 100, "{r}");
    // `--tuning` sets them, and the result says so.
    let out = bench(&["--tuning", "threads=slabs", "--tuning", "refit_steps=7"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!((r["tuning"]["threads"].as_str(), r["refit_steps"].as_u64()), (Some("slabs"), Some(7)), "{r}");
    // A bad name or value is refused before anything runs, naming it and what it takes.
    for (arg, needle) in [
        ("threads=two", "expected one, slabs or rows"),
        ("defer=1", "unknown tuning 'defer'"),
        ("refit_steps=0", "expected a step count >= 1"),
        ("wg_collide", "expected NAME=VALUE"),
    ] {
        let out = bench(&["--tuning", arg]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(needle), "{arg}: {err}");
    }
}

#[test]
fn endless_huge_or_deep_input_files_are_refused_quickly() {
    let dir = tempfile::tempdir().unwrap();
    let deep = dir.path().join("deep.yaml");
    std::fs::write(&deep, format!("dt: {}0.001{}\n", "[".repeat(100_000), "]".repeat(100_000))).unwrap();
    let twice = dir.path().join("twice.yaml");
    std::fs::write(&twice, "dt: 0.0001\ndt: 0.0002\n").unwrap();
    let t = std::time::Instant::now();
    for (args, needle) in [
        (vec!["simulate", "--backend", "cpu", "--steps", "1", "--config", "/dev/zero"], "not a regular file"),
        (vec!["simulate", "--backend", "cpu", "--steps", "1", "--load", "/dev/zero"], "no end_header"),
        (vec!["simulate", "--backend", "cpu", "--steps", "1", "--load", "nope.ply"], "nope.ply"),
        (vec!["simulate", "--backend", "cpu", "--steps", "1", "--config", deep.to_str().unwrap()], "nested deeper"),
        (vec!["simulate", "--backend", "cpu", "--steps", "1", "--config", twice.to_str().unwrap()], "'dt' is given twice"),
        // Refused before a single particle is allocated (68 GB would abort the process).
        (vec!["simulate", "--backend", "cpu", "--steps", "1", "--particles", "4294967295"], "exceeds the limit"),
        (vec!["simulate", "--backend", "cpu", "--steps", "1", "--particles", "0"], "at least 1"),
        (vec!["simulate", "--backend", "cpu", "--steps", "1", "--set", "dt=1e-45"], "dt"),
    ] {
        let out = bin().args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(needle), "{args:?}: {err}");
        assert_eq!(err.matches(needle).count(), 1, "the reason is said once: {err}");
        assert!(!err.contains("exceeds the limit 0"), "{err}");
    }
    assert!(t.elapsed().as_secs() < 30, "{:?}", t.elapsed());
}

#[test]
fn save_and_stats_fail_loudly_and_never_destroy_the_old_file() {
    // --stats to a full device: the flush error is the run's error.
    let out = bin().args(["simulate", "--backend", "cpu", "--particles", "64", "--steps", "20", "--stats", "/dev/full"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("/dev/full"), "{err}");
    // --save into a directory that does not exist: refused before the run, not after it.
    let t = std::time::Instant::now();
    let out = bin()
        .args(["simulate", "--backend", "cpu", "--particles", "64", "--steps", "100000000", "--save", "/nonexistent/dir/end.ply"])
        .output()
        .unwrap();
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("--save"));
    assert!(t.elapsed().as_secs() < 20, "the bad path was found only after the run: {:?}", t.elapsed());
    // A full disk (a 64 KiB tmpfs; root, as CI runs) while replacing a good file keeps it whole.
    let dir = tempfile::tempdir().unwrap();
    let mnt = dir.path().join("small");
    std::fs::create_dir(&mnt).unwrap();
    let mounted = Command::new("mount").args(["-t", "tmpfs", "-o", "size=64k", "tmpfs", mnt.to_str().unwrap()]).status().unwrap();
    assert!(mounted.success(), "mount a tmpfs (the tests run as root)");
    let good = mnt.join("end.ply");
    let ok = bin()
        .args(["simulate", "--backend", "cpu", "--particles", "100", "--steps", "1", "--save", good.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    let before = std::fs::read(&good).unwrap();
    let out = bin()
        .args(["simulate", "--backend", "cpu", "--particles", "8000", "--steps", "1", "--save", good.to_str().unwrap()])
        .output()
        .unwrap();
    let after = std::fs::read(&good).unwrap();
    let leftovers: Vec<_> = std::fs::read_dir(&mnt).unwrap().map(|e| e.unwrap().file_name()).collect();
    let _ = Command::new("umount").arg(&mnt).status();
    assert!(!out.status.success(), "8,000 particles (192 KB) do not fit in 64 KiB");
    assert_eq!(after, before, "the old file changed");
    assert_eq!(leftovers.len(), 1, "temporary files left: {leftovers:?}");
}

#[test]
fn a_loaded_state_from_another_scene_is_reported() {
    // The sample's state (box [-1, 1]^3) in the default scene (floor at z = 0): said, with the count.
    let dir = tempfile::tempdir().unwrap();
    let ply = dir.path().join("sample.ply");
    let save = bin()
        .args(["simulate", "--backend", "cpu", "--preset", "cuda-sample", "--particles", "512", "--steps", "1", "--save"])
        .arg(&ply)
        .output()
        .unwrap();
    assert!(save.status.success());
    let same =
        bin().args(["simulate", "--backend", "cpu", "--preset", "cuda-sample", "--steps", "1", "--load"]).arg(&ply).output().unwrap();
    assert!(same.status.success() && !String::from_utf8_lossy(&same.stderr).contains("outside the box"));
    let other = bin().args(["simulate", "--backend", "cpu", "--steps", "1", "--load"]).arg(&ply).output().unwrap();
    let err = String::from_utf8_lossy(&other.stderr);
    assert!(other.status.success() && err.contains("512 particles lie outside the box"), "{err}");
}

#[test]
fn the_sweep_stops_at_a_count_the_cpu_finishes_and_streams_json_lines() {
    // The default steps (2,000): each case is cut to a few seconds on the CPU, one JSON line
    // each as it is measured, a progress line each on a stderr that is no terminal.
    let t0 = std::time::Instant::now();
    let out = bin()
        .env("RUST_LOG", "info")
        .args(["bench", "--backend", "cpu", "--sweep", "--sweep-one-grid", "--warmup", "0", "--json"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let counts: Vec<u64> = lines.iter().map(|r| r["particles"].as_u64().unwrap()).collect();
    assert_eq!(counts, [16_384, 65_536, 262_144]);
    assert!(lines.iter().all(|r| r["steps"].as_u64().unwrap() as f64 * r["particles"].as_f64().unwrap() <= 2.0e7 + 262_144.0 * 20.0));
    assert!(err.contains("sweep case 3/3"), "{err}");
    assert!(t0.elapsed().as_secs() < 120, "{:?}", t0.elapsed());
}

#[test]
fn bench_defaults_to_the_cuda_sample_scene_and_takes_preset_default_in_either_spelling() {
    let box_of = |extra: &[&str]| {
        let mut args = vec!["bench", "--backend", "cpu", "--particles", "512", "--steps", "2", "--warmup", "0", "--json"];
        args.extend_from_slice(extra);
        let out = bin().args(args).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        r["box_size"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect::<Vec<_>>()
    };
    assert_eq!(box_of(&[]), [2.0, 2.0, 2.0], "the sample's box");
    let default_box = [1.600000023841858, 1.600000023841858, 1.600000023841858];
    assert_eq!(box_of(&["--preset", "default"]), default_box);
    assert_eq!(box_of(&["--preset=default"]), default_box);
}

#[test]
fn offline_commands_keep_the_presets_count_on_the_cpu() {
    // Only the node picks a smaller count (measured at start); `simulate` runs the scene it is given.
    let out = bin().env("RUST_LOG", "info").args(["simulate", "--backend", "cpu", "--steps", "1"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success() && err.contains("1 steps of 16384 particles") && !err.contains("CPU backend:"), "{err}");
}

#[test]
fn a_count_beyond_the_address_space_limit_is_refused_with_the_estimate() {
    // Under `prlimit --as` (1.5 GB) 20,000,000 particles (4.8 GB) are refused before anything is
    // allocated, naming the memory the limit leaves; without the check the allocation aborted.
    let out = Command::new("prlimit")
        .args([
            "--as=1500000000",
            env!("CARGO_BIN_EXE_particle_sim"),
            "simulate",
            "--backend",
            "cpu",
            "--particles",
            "20000000",
            "--steps",
            "1",
        ])
        .env("RUST_LOG", "warn")
        .output()
        .expect("prlimit (util-linux)");
    let err = String::from_utf8_lossy(&out.stderr);
    // A clean refusal (exit 2, as every bad argument), not SIGABRT.
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("exceeds the limit") && err.contains("GiB of memory available"), "{err}");
}

#[test]
fn the_params_table_lines_up_in_every_row() {
    let out = bin().arg("params").output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    for section in text.split("\n\n") {
        let mut lines = section.lines().skip_while(|l| !l.starts_with("name"));
        let header = lines.next().unwrap();
        let cols: Vec<usize> = ["unit", "default", "description"].iter().map(|c| header.find(c).unwrap()).collect();
        for row in lines {
            for &c in &cols {
                let b = row.as_bytes();
                assert!(b[c - 1] == b' ' && (b[c] != b' ' || row[c..].starts_with("  ")), "column {c} of '{row}'");
            }
        }
    }
}

#[test]
fn a_picture_of_the_same_scene_has_the_same_bytes() {
    // docs/render_pictures.sh relies on it: the CPU reference repeats bit for bit and the PNG is
    // written whole (to a temporary name, then renamed).
    let dir = tempfile::tempdir().unwrap();
    let render = |name: &str| {
        let out = dir.path().join(name);
        let r = bin()
            .args([
                "render",
                "--preset",
                "cuda-sample",
                "--backend",
                "cpu",
                "--particles",
                "2048",
                "--steps",
                "60",
                "--width",
                "96",
                "--height",
                "64",
                "--out",
            ])
            .arg(&out)
            .output()
            .unwrap();
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        std::fs::read(out).unwrap()
    };
    let (a, b) = (render("a.png"), render("b.png"));
    assert!(a.starts_with(b"\x89PNG") && a == b);
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2, "a temporary was left behind");
}

#[test]
fn a_run_that_diverges_says_so() {
    // A state packed far beyond close packing explodes under the seed's law: finite, but no
    // longer a simulation.
    let dir = tempfile::tempdir().unwrap();
    let ply = dir.path().join("dense.ply");
    let save = bin()
        .args(["simulate", "--backend", "cpu", "--preset", "cuda-sample", "--particles", "2048", "--steps", "1", "--save"])
        .arg(&ply)
        .output()
        .unwrap();
    assert!(save.status.success());
    let small_box = ["--set", "world_min=-0.1,-0.1,0", "--set", "world_max=0.1,0.1,0.2"];
    let seed = ["simulate", "--backend", "cpu", "--preset", "default"];
    let out = bin().args(seed).args(["--steps", "100"]).args(small_box).arg("--load").arg(&ply).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("will explode") && err.contains("the simulation diverged"), "{err}");
    // A scene that settles says nothing of the kind.
    let out = bin().args(seed).args(["--particles", "2048", "--steps", "300"]).output().unwrap();
    assert!(!String::from_utf8_lossy(&out.stderr).contains("diverged"));
}

#[test]
fn the_readme_holds_the_parameter_tables_the_registry_makes() {
    let out = bin().args(["params", "--markdown"]).output().unwrap();
    assert!(out.status.success());
    let table = String::from_utf8(out.stdout).unwrap();
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let begin = readme.find("<!-- params:begin").expect("README has the params block");
    let start = begin + readme[begin..].find('\n').unwrap() + 1;
    let end = readme.find("<!-- params:end -->").expect("README ends the params block");
    assert_eq!(
        &readme[start..end],
        table,
        "README.md's parameter tables drifted: paste `particle_sim params --markdown` between the markers"
    );
}
