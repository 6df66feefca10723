//! `particle_sim`: CLI entry. The only user of `anyhow`.

use std::io::Write;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Parser;

use particle_sim::bench::{self, BenchConfig};
use particle_sim::cli::{BenchArgs, Cli, Command, RunArgs, SceneArgs, SimulateArgs};
use particle_sim::params::Preset;
use particle_sim::ros::start::ros_args::RosArgs;
use particle_sim::sim::SceneConfig;
use particle_sim::sim::Simulation;
use particle_sim::stats::{Stats, CSV_HEADER};

/// The Vulkan and windowing libraries warn when `XDG_RUNTIME_DIR` is unset or not a directory
/// (none is needed offscreen): give them a private one then.
fn ensure_runtime_dir() {
    let ok = std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| std::path::Path::new(&d).is_dir());
    if !ok {
        let dir = std::env::temp_dir().join(format!("particle_sim-xdg-{}", std::process::id()));
        if std::fs::create_dir_all(&dir).is_ok() {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
            std::env::set_var("XDG_RUNTIME_DIR", &dir);
        }
    }
}

/// The log's filter: the level (`--ros-args --log-level`, else info), the vendored and driver
/// crates at warn (RustDDS at info writes thousands of lines a minute; ros2-client's ROS_DISTRO
/// check is noise where no ROS is installed), then `RUST_LOG`'s directives, which win for what
/// they name: `RUST_LOG=info` keeps the vendored crates at warn, `RUST_LOG=rustdds=debug` does not.
fn log_filter(level: Option<&str>) -> String {
    let ours = format!(
        "{},rustdds=warn,rustdds::network::udp_sender=error,ros2_client=warn,ros2_client::distributions=error,\
         wgpu_core=warn,wgpu_hal=warn,naga=warn",
        level.unwrap_or("info")
    );
    match std::env::var("RUST_LOG") {
        // A bare level (`info`) is the default level: it goes first, before the crates' levels.
        Ok(user) if !user.trim().is_empty() => {
            let (bare, named): (Vec<&str>, Vec<&str>) =
                user.split(',').map(str::trim).filter(|d| !d.is_empty()).partition(|d| !d.contains('='));
            let rest = ours.split_once(',').map_or("", |(_, r)| r);
            let default = bare.last().copied().unwrap_or(level.unwrap_or("info"));
            [default, rest].into_iter().chain(named).collect::<Vec<_>>().join(",")
        }
        _ => ours,
    }
}

fn main() -> ExitCode {
    ensure_runtime_dir();
    // `--ros-args ...` (as `ros2 run` and `launch_ros` pass them) are split off first.
    let (argv, ros) = match particle_sim::ros::start::ros_args::split(std::env::args()) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    env_logger::Builder::new().parse_filters(&log_filter(ros.log_level.as_deref())).format_timestamp_millis().init();
    match run(argv, ros) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn run(argv: Vec<String>, ros: RosArgs) -> Result<ExitCode> {
    let cli = Cli::parse_from(argv);
    match cli.command {
        Some(Command::Simulate(a)) => simulate(a),
        Some(Command::Bench(a)) => bench_cmd(a),
        Some(Command::Render(a)) => render_cmd(a),
        Some(Command::Params(a)) => {
            let table = if a.markdown { particle_sim::params_table::params_markdown() } else { particle_sim::params_table::params_table() };
            print!("{table}");
            Ok(ExitCode::SUCCESS)
        }
        Some(Command::Spheres(a)) => spheres(a),
        Some(Command::Run(a)) => run_node(&a, ros),
        None => run_node(&cli.run, ros),
    }
}

/// The scene of `args`, the adapter defaulting to wgpu's `WGPU_ADAPTER_NAME` (read here, the
/// front end, so the library reads no environment of its own).
fn resolve(args: &SceneArgs) -> Result<SceneConfig> {
    let mut scene = args.resolve()?;
    if scene.engine.adapter.is_none() {
        scene.engine.adapter = std::env::var("WGPU_ADAPTER_NAME").ok().filter(|s| !s.is_empty());
    }
    Ok(scene)
}

/// `particle_sim spheres`: the fit of a URDF as a cuRobo sphere file on stdout, what it took on
/// stderr. The mesh paths come from the environment here, the front end.
fn spheres(a: particle_sim::cli::SpheresArgs) -> Result<ExitCode> {
    use particle_sim::robot::{self, mesh::MeshResolver, FitOptions};
    let access = particle_sim::textfile::Access::anywhere();
    let text = particle_sim::textfile::read_bounded(&a.urdf, robot::MAX_DESCRIPTION_BYTES as u64, &access)?;
    let shown = a.urdf.display().to_string();
    let model = robot::parse(&text).with_context(|| shown.clone())?;
    let env = |k: &str| std::env::var(k).unwrap_or_default();
    let resolver = MeshResolver::from_paths(&env("AMENT_PREFIX_PATH"), &env("ROS_PACKAGE_PATH"), a.urdf.parent(), &[], false);
    let t0 = std::time::Instant::now();
    let fitted = robot::fit_robot(&model, &resolver, FitOptions { tolerance: a.tolerance as f32, budget: a.budget })
        .with_context(|| shown.clone())?;
    let (links, spheres, secs) = (fitted.set.links.len(), fitted.set.total(), t0.elapsed().as_secs_f64());
    eprintln!("{shown}: {links} links, {spheres} spheres within {} m ({} mesh files) in {secs:.2} s", fitted.tolerance, fitted.meshes);
    print!(
        "{}",
        fitted.set.to_yaml(&format!("particle_sim spheres {shown}: {links} links, {spheres} spheres within {} m", fitted.tolerance))
    );
    Ok(ExitCode::SUCCESS)
}

fn run_node(a: &RunArgs, ros: RosArgs) -> Result<ExitCode> {
    let cfg = a.config(resolve(&a.scene)?, ros)?;
    particle_sim::ros::node::run(cfg)?;
    Ok(ExitCode::SUCCESS)
}

fn simulate(a: SimulateArgs) -> Result<ExitCode> {
    let scene = resolve(&a.scene)?;
    // Where the run ends must be writable before it starts.
    if let Some(p) = &a.save {
        particle_sim::ply::check_writable(p).context("--save")?;
    }
    let loaded = a.load.as_ref().map(|p| particle_sim::ply::load(p)).transpose()?;
    let n = loaded.as_ref().map(|s| s.len() as u32);
    let mut sim = scene.open(n)?;
    if let Some(state) = loaded {
        warn_misfit(&scene.params, &state);
        sim.load(state)?;
    }
    let mut csv = match &a.stats {
        Some(p) => {
            let mut f = std::io::BufWriter::new(std::fs::File::create(p).with_context(|| format!("{}", p.display()))?);
            writeln!(f, "{CSV_HEADER}")?;
            Some(f)
        }
        None => None,
    };
    let every = a.stats_every.max(1);
    let bar = steps_bar(a.steps)?;
    let mut write_row = |sim: &mut Simulation| -> Result<()> {
        if let Some(f) = csv.as_mut() {
            let s = sim.snapshot()?;
            writeln!(f, "{}", Stats::of(&s.particles).csv_row(s.step, s.sim_time))?;
        }
        Ok(())
    };
    write_row(&mut sim)?;
    let t0 = std::time::Instant::now();
    let mut done = 0u64;
    while done < a.steps {
        let chunk = (every - done % every).min(a.steps - done);
        sim.step(chunk as u32)?;
        done += chunk;
        bar.set_position(done);
        if done.is_multiple_of(every) || done == a.steps {
            write_row(&mut sim)?;
        }
    }
    bar.finish_and_clear();
    // A write error the buffer held back (a full disk) fails the run, not the drop.
    if let (Some(f), Some(p)) = (csv.as_mut(), &a.stats) {
        f.flush().with_context(|| format!("--stats {}", p.display()))?;
    }
    let snap = sim.snapshot()?;
    let secs = t0.elapsed().as_secs_f64();
    let st = Stats::of(&snap.particles);
    log::info!(
        "{} steps of {} particles in {:.2} s ({:.0} steps/s) on {}; ke/particle {:.3e}, max speed {:.3e}",
        a.steps,
        sim.len(),
        secs,
        a.steps as f64 / secs,
        sim.backend_name(),
        st.ke_per_particle,
        st.max_speed
    );
    if !st.finite {
        anyhow::bail!("the state became non-finite (unstable parameters?)");
    }
    if let Some(w) = particle_sim::scene::divergence(sim.params(), st.max_speed) {
        log::warn!("{w}");
    }
    if let Some(p) = &a.save {
        particle_sim::ply::save(p, &snap.by_id())?;
    }
    Ok(ExitCode::SUCCESS)
}

fn bench_cmd(a: BenchArgs) -> Result<ExitCode> {
    let mut scene_args = a.scene.clone();
    // Benchmarks default to the sample's scene (its help says so).
    scene_args.preset.get_or_insert(Preset::CudaSample);
    let mut scene = resolve(&scene_args)?;
    a.apply_tuning(&mut scene.engine, &mut scene.grid)?;
    let cfg = BenchConfig {
        params: scene.params,
        particles: scene.particles,
        steps: a.steps,
        warmup: a.warmup,
        engine: scene.engine.clone(),
        grid: scene.grid,
        spheres: a.spheres,
        bodies: a.bodies,
    };
    // --json: one line per configuration as soon as it is measured (JSON Lines): the result, or
    // {"error": "..."}.
    let json_line = |r: &Result<bench::BenchResult, String>| {
        let v = match r {
            Ok(r) => serde_json::to_value(r).unwrap_or_default(),
            Err(e) => serde_json::json!({ "error": e }),
        };
        let mut out = std::io::stdout().lock();
        let _ = writeln!(out, "{v}").and_then(|_| out.flush());
    };
    let results: Vec<Result<bench::BenchResult, String>> = if a.sweep {
        let max = match a.sweep_max {
            Some(m) => m,
            None => bench::default_sweep_max(&cfg.engine)?,
        };
        bench::sweep(&cfg, a.sweep_min..=max, !a.sweep_one_grid, |r| {
            if a.json {
                json_line(r)
            }
        })?
    } else {
        let r = bench::run(&cfg).map_err(|e| e.to_string());
        if a.json {
            json_line(&r);
        }
        vec![r]
    };
    if !a.json {
        for r in &results {
            match r {
                Ok(r) => {
                    println!(
                        "{:>9} particles {:?} grid {:?}: {:.0} steps/s, {:.3e} particle-steps/s on {}",
                        r.particles, r.strategy, r.grid, r.steps_per_second, r.particle_steps_per_second, r.backend
                    );
                    if let Some(st) = &r.stage_ms {
                        let parts: Vec<String> = st.iter().filter(|(_, t)| *t > 0.0).map(|(n, t)| format!("{n} {t:.4} ms")).collect();
                        println!("          stages: {}", parts.join(", "));
                    }
                }
                Err(e) => println!("error: {e}"),
            }
        }
    }
    Ok(if results.iter().any(|r| r.is_err()) { ExitCode::from(1) } else { ExitCode::SUCCESS })
}

/// A progress bar of `steps` steps on stderr (hidden where stderr is not a terminal).
fn steps_bar(steps: u64) -> Result<indicatif::ProgressBar> {
    let bar = indicatif::ProgressBar::new(steps);
    bar.set_style(indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} steps {per_sec} eta {eta}")?);
    Ok(bar)
}

/// Warns of a `--load`ed state that does not fit the scene.
fn warn_misfit(p: &particle_sim::params::SimParams, state: &particle_sim::particles::Particles) {
    for w in particle_sim::scene::misfit(p, state) {
        log::warn!("--load: {w}");
    }
}

fn render_cmd(a: particle_sim::cli::RenderArgs) -> Result<ExitCode> {
    let scene = resolve(&a.scene)?;
    let loaded = a.load.as_ref().map(|p| particle_sim::ply::load(p)).transpose()?;
    let n = loaded.as_ref().map(|s| s.len() as u32);
    let particle_sim::render::CameraView { camera: cam, coloring } =
        a.camera.camera(&scene.params, (a.image.width, a.image.height, a.image.fov))?;
    let mut sim = scene.open(n)?;
    if let Some(state) = loaded {
        warn_misfit(&scene.params, &state);
        sim.load(state)?;
    }
    if let Some(k) = a.every {
        anyhow::ensure!(k > 0, "--every must be at least 1");
        std::fs::create_dir_all(&a.out_dir).with_context(|| format!("{}", a.out_dir.display()))?;
    }
    let mut done = 0u64;
    let mut frame = 0u64;
    let bar = steps_bar(a.steps)?;
    loop {
        if let Some(k) = a.every {
            if done.is_multiple_of(k) {
                let path = a.out_dir.join(format!("frame_{frame:06}.png"));
                sim.render(&cam, coloring)?.save_png(&path)?;
                frame += 1;
            }
        }
        if done >= a.steps {
            break;
        }
        // At most 500 steps a call, so that the bar moves.
        let chunk = a.every.map(|k| k - done % k).unwrap_or(a.steps - done).min(a.steps - done).min(500);
        sim.step(chunk as u32)?;
        done += chunk;
        bar.set_position(done);
    }
    bar.finish_and_clear();
    // Frame cost: the steps finished first; the first frame builds the pipelines, so time the next.
    sim.sync()?;
    let img = sim.render(&cam, coloring)?;
    let t0 = std::time::Instant::now();
    let frames = 5;
    for _ in 0..frames {
        sim.render(&cam, coloring)?;
    }
    log::info!(
        "{}x{} image of {} particles: {:.2} ms per frame (render + readback) on {}",
        img.width,
        img.height,
        sim.len(),
        t0.elapsed().as_secs_f64() * 1e3 / frames as f64,
        sim.backend_name()
    );
    img.save_png(&a.out)?;
    Ok(ExitCode::SUCCESS)
}
