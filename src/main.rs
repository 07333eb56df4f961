//! The `latticeray` command line: a thin layer over the library.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use latticeray::bench::{BenchConfig, CellResult};
use latticeray::job::{load_volume, run_loaded, Scene};
use latticeray::lattice::{trace_segment, Lattice, LatticeKind, Tracer};
use latticeray::render::write_atomic;
use latticeray::stress::Suite;

/// Large buffers on huge pages: a job's fresh memory costs far fewer page faults.
#[global_allocator]
static ALLOCATOR: latticeray::memory::HugePageAlloc = latticeray::memory::HugePageAlloc;

#[derive(Parser)]
#[command(
    name = "latticeray",
    version,
    about = "Ray casting of BCC and FCC lattice volumes"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the lattice points a line visits, one JSON line {"x": [wx, wy, wz]} each.
    Trace {
        /// cc, bcc or fcc.
        #[arg(long)]
        lattice: LatticeKind,
        /// Start point in world coordinates, X,Y,Z.
        #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
        from: [f64; 3],
        /// End point in world coordinates, X,Y,Z.
        #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
        to: [f64; 3],
        /// Cube side a of the lattice (its origin is at world 0).
        #[arg(long, default_value_t = 1.0)]
        spacing: f64,
        /// The exact Voronoi cell walk instead of the paper's line.
        #[arg(long)]
        walk: bool,
    },
    /// Render a scene (a JSON file; see the README) to DIR/image.png, DIR/stats.json and
    /// the asked buffers (DIR/image_0000.png, … for several views).
    Render {
        /// The scene JSON file.
        scene: PathBuf,
        /// Output directory (created if missing).
        #[arg(long)]
        out: PathBuf,
    },
    /// Run the HTTP service (see the README and api/openapi.json); LATTICERAY_TOKEN, when
    /// set, is the bearer token every endpoint but /healthz asks for.
    Serve(Box<latticeray::server::ServeArgs>),
    /// Print the service's OpenAPI 3.1 document (committed as api/openapi.json).
    Openapi,
    /// GET /healthz of a running service; exits non-zero unless it answers 200.
    Healthcheck {
        #[arg(long, default_value = "127.0.0.1:8080")]
        addr: std::net::SocketAddr,
    },
    /// Run time against error over lattice × samples × estimator × tracer × antialias on
    /// four synthetic signals: DIR/results.csv, results.json and PNG plots.
    Bench {
        /// The smaller matrix (n = 32, 64² pixels) instead of n = 64, 128².
        #[arg(long)]
        quick: bool,
        /// Output directory (created if missing).
        #[arg(long)]
        out: PathBuf,
    },
    /// The stress suite: edge-case scenes that must render sanely or fail clearly.
    Stress {
        /// Only this group: rays, eyes, volumes or camera.
        #[arg(long)]
        group: Option<String>,
        /// Skip the largest image (MAX_IMAGE_SIDE², the only slow case).
        #[arg(long)]
        quick: bool,
    },
}

fn parse_point(s: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let values: Result<Vec<f64>, _> = parts.iter().map(|p| p.parse::<f64>()).collect();
    match values {
        Ok(v) if v.len() == 3 => Ok([v[0], v[1], v[2]]),
        _ => Err(format!("expected three numbers X,Y,Z, got '{s}'")),
    }
}

fn trace(
    kind: LatticeKind,
    from: [f64; 3],
    to: [f64; 3],
    spacing: f64,
    walk: bool,
) -> Result<(), String> {
    let lattice = Lattice::new(kind, spacing, [0.0; 3]).map_err(|e| e.to_string())?;
    let tracer = if walk { Tracer::Walk } else { Tracer::Line };
    let points = trace_segment(
        kind,
        lattice.to_lattice(from),
        lattice.to_lattice(to),
        tracer,
    )
    .map_err(|e| e.to_string())?;
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    for p in points {
        let line = serde_json::json!({ "x": lattice.point_to_world(p.point) });
        if let Err(e) = writeln!(out, "{line}") {
            return broken_pipe_is_fine(e);
        }
    }
    out.flush().or_else(broken_pipe_is_fine)
}

/// A reader that stops early (`| head`) is not an error.
fn broken_pipe_is_fine(e: std::io::Error) -> Result<(), String> {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        Ok(())
    } else {
        Err(format!("cannot write the output: {e}"))
    }
}

fn render(scene_path: &Path, out: &Path) -> Result<(), String> {
    let text = std::fs::read_to_string(scene_path)
        .map_err(|e| format!("cannot read the scene {}: {e}", scene_path.display()))?;
    let scene = Scene::from_json(&text).map_err(|e| e.to_string())?;
    let loading = std::time::Instant::now();
    let input = load_volume(&scene.volume).map_err(|e| e.to_string())?;
    let load_ms = loading.elapsed().as_secs_f64() * 1e3;
    let tty = std::io::stderr().is_terminal();
    let progress = |f: f64| {
        if tty {
            let done = (f * 30.0).round() as usize;
            eprint!(
                "\r[{}{}] {:3.0}%",
                "#".repeat(done),
                " ".repeat(30 - done.min(30)),
                f * 100.0
            );
        }
        true
    };
    let output = run_loaded(&scene, input, load_ms, &progress).map_err(|e| e.to_string())?;
    if tty {
        eprintln!();
    }
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let mut written = Vec::new();
    output.put_files(&mut |name: &str, bytes: &[u8]| -> Result<(), String> {
        let path = out.join(name);
        write_atomic(&path, bytes).map_err(|e| e.to_string())?;
        written.push(path);
        Ok(())
    })?;
    let stats = serde_json::to_vec_pretty(&output.stats).map_err(|e| e.to_string())?;
    let stats_path = out.join("stats.json");
    write_atomic(&stats_path, &stats).map_err(|e| e.to_string())?;
    written.push(stats_path);
    for p in written {
        println!("wrote {}", p.display());
    }
    Ok(())
}

fn bench(quick: bool, out: &Path) -> Result<(), String> {
    let config = if quick {
        BenchConfig::quick()
    } else {
        BenchConfig::full()
    };
    let mut each = |i: usize, n: usize, row: &CellResult| {
        let error = row
            .normal_mean_deg
            .map_or_else(|| "-".to_string(), |e| format!("{e:.3}°"));
        eprintln!(
            "[{:4}/{n}] {}: {:.1} ms, normal error {error}{}",
            i + 1,
            row.label(),
            row.total_ms,
            row.failure
                .as_deref()
                .map(|f| format!(" (failed: {f})"))
                .unwrap_or_default()
        );
    };
    let report = latticeray::bench::run(&config, out, &mut each).map_err(|e| e.to_string())?;
    println!(
        "{} cells ({} failed) in {:.1} s; wrote {}/results.csv, results.json, \
         error_vs_time.png, error_vs_samples.png",
        report.cells.len(),
        report.failures(),
        report.wall_s,
        out.display()
    );
    for front in &report.pareto {
        println!("Pareto front, {}:", front.signal);
        for c in &front.cells {
            println!(
                "  {:9.1} ms  {:.3}°  {}",
                c.total_ms,
                c.normal_mean_deg.unwrap_or(f64::NAN),
                c.label()
            );
        }
    }
    for c in &report.lattices_vs_cc {
        let show = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |x| format!("{x:.3}"));
        println!(
            "{} {} {}/cc: error ratio at equal samples {} ({} pairs), depth p95 ratio {}, \
             samples ratio at equal error {} ({} points)",
            c.signal,
            c.estimator,
            c.lattice,
            show(c.error_ratio),
            c.pairs,
            show(c.depth_p95_ratio),
            show(c.samples_ratio_at_equal_error),
            c.equal_error_points
        );
    }
    Ok(())
}

fn stress(group: Option<&str>, quick: bool) -> Result<(), String> {
    let suite = if quick { Suite::Test } else { Suite::Full };
    let cases = latticeray::stress::cases(suite, group);
    if cases.is_empty() {
        return Err("no stress cases in that group: expected rays, eyes, volumes or camera".into());
    }
    let start = std::time::Instant::now();
    let outcomes = latticeray::stress::run_all(&cases, &mut |o| match &o.problem {
        None => eprintln!("ok    {:8.1} ms  [{}] {}", o.ms, o.group, o.name),
        Some(p) => eprintln!("FAIL  {:8.1} ms  [{}] {}: {p}", o.ms, o.group, o.name),
    });
    let failed = outcomes.iter().filter(|o| o.problem.is_some()).count();
    println!(
        "{} stress cases, {failed} failed, in {:.1} s",
        outcomes.len(),
        start.elapsed().as_secs_f64()
    );
    if failed > 0 {
        Err(format!("{failed} stress cases failed"))
    } else {
        Ok(())
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Trace {
            lattice,
            from,
            to,
            spacing,
            walk,
        } => trace(lattice, from, to, spacing, walk),
        Command::Render { scene, out } => render(&scene, &out),
        Command::Serve(args) => latticeray::server::serve(&args).map_err(|e| e.to_string()),
        Command::Openapi => {
            print!("{}", latticeray::server::openapi_json());
            Ok(())
        }
        Command::Healthcheck { addr } => latticeray::server::healthcheck(addr),
        Command::Bench { quick, out } => bench(quick, &out),
        Command::Stress { group, quick } => stress(group.as_deref(), quick),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(msg) => {
            eprintln!("latticeray: {msg}");
            ExitCode::FAILURE
        }
    }
}
