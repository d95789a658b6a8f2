//! `vrbridge simulate`: runs the built-in corridor simulator as fast as it
//! can and summarises it (text, or one JSON object with `--json`), with
//! optional speed-profile plots like the paper's figures.

use anyhow::{bail, Context};
use corridor::{Mode, RunConfig, Scenario, SimReport, SpeedTraces};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Traffic to simulate.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum ModeArg {
    /// Every vehicle human-driven (Wiedemann 99 or IDM, yielding by gap acceptance).
    Baseline,
    /// CAVs under the VD controller inside control zones (share: --penetration).
    Optimal,
}

/// Arguments of `vrbridge simulate`.
#[derive(clap::Args)]
pub struct SimulateArgs {
    /// Scenario file (TOML); the built-in Mcity corridor when omitted.
    #[arg(long, value_name = "FILE")]
    scenario: Option<PathBuf>,
    /// Baseline (all human) or optimal (VD-controlled CAVs).
    #[arg(long, value_enum)]
    mode: ModeArg,
    /// Share of CAVs among new vehicles in optimal mode, 0..1 [default: 1].
    #[arg(long, value_name = "0..1")]
    penetration: Option<f64>,
    /// Seed of the run's random numbers [default: the scenario's].
    #[arg(long)]
    seed: Option<u64>,
    /// Simulated seconds [default: the scenario's].
    #[arg(long, value_name = "SECONDS")]
    duration: Option<f64>,
    /// Print the report as one JSON object on stdout.
    #[arg(long)]
    json: bool,
    /// Write speed-profile plots (SVG and PNG) into this directory.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
}

/// Runs the subcommand.
pub fn run(args: SimulateArgs) -> anyhow::Result<ExitCode> {
    let scenario = match &args.scenario {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading scenario {}", path.display()))?;
            Scenario::from_toml(&text).with_context(|| format!("scenario {}", path.display()))?
        }
        None => Scenario::mcity_corridor(),
    };
    let mode = match args.mode {
        ModeArg::Baseline => Mode::Baseline,
        ModeArg::Optimal => Mode::Optimal,
    };
    let seed = args.seed.unwrap_or(scenario.seed);
    let mut config = RunConfig::new(mode, seed);
    if let Some(p) = args.penetration {
        if !(p.is_finite() && (0.0..=1.0).contains(&p)) {
            bail!("--penetration must be within 0..1 (got {p})");
        }
        if mode == Mode::Baseline && p > 0.0 {
            bail!("--penetration applies to --mode optimal; baseline has no CAVs");
        }
        config.penetration = p;
    }
    config.record_traces = args.plot.is_some();
    let duration_s = args.duration.unwrap_or(scenario.duration_s);
    if !(duration_s.is_finite() && duration_s > 0.0) {
        bail!("--duration must be a positive number of seconds (got {duration_s})");
    }
    if duration_s <= scenario.warmup_s {
        eprintln!(
            "warning: the run ({duration_s} s) ends within the warm-up ({} s): nothing is measured",
            scenario.warmup_s
        );
    }

    let bar = ProgressBar::new(duration_s.ceil() as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} {msg} [{bar:40}] {pos}/{len} s simulated ({elapsed})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar.set_message(format!("{} seed {seed}", mode.as_str()));
    let started = std::time::Instant::now();
    let (report, traces) = corridor::run(&scenario, config, duration_s, |t| {
        bar.set_position(t as u64)
    })
    .context("starting the simulator")?;
    bar.finish_and_clear();
    let wall_s = started.elapsed().as_secs_f64();

    if let Some(dir) = &args.plot {
        let traces = traces.context("the simulator recorded no speed profiles")?;
        let files = plot::write(dir, &report, &traces)?;
        for f in files {
            eprintln!("wrote {}", f.display());
        }
    }

    let mut out = std::io::stdout().lock();
    if args.json {
        serde_json::to_writer(&mut out, &report).context("writing the report")?;
        writeln!(out)?;
    } else {
        write_summary(&mut out, &report, wall_s)?;
    }
    Ok(ExitCode::SUCCESS)
}

fn write_summary(out: &mut impl Write, r: &SimReport, wall_s: f64) -> anyhow::Result<()> {
    writeln!(
        out,
        "{} — {} mode, penetration {:.2}, seed {}, {:.0} s simulated in {:.2} s ({:.0}x real time)",
        r.scenario,
        r.mode.as_str(),
        r.penetration,
        r.seed,
        r.duration_s,
        wall_s,
        r.duration_s / wall_s.max(1e-9)
    )?;
    writeln!(
        out,
        "vehicles: {} entered, {} test-route vehicles measured (entered after the {:.0} s warm-up and completed)",
        r.vehicles_entered, r.vehicles_completed, r.warmup_s
    )?;
    writeln!(
        out,
        "{:<12} {:>14} {:>10} {:>14} {:>8}",
        "zone", "travel time s", "MPGe", "kWh/vehicle", "stops"
    )?;
    for z in &r.zones {
        writeln!(
            out,
            "{:<12} {:>14.2} {:>10.1} {:>14.4} {:>8.2}",
            z.name, z.travel_time_s, z.mpge, z.energy_kwh_per_vehicle, z.stops_per_vehicle
        )?;
    }
    writeln!(
        out,
        "{:<12} {:>14.2} {:>10.1} {:>14.4} {:>8.2}",
        "corridor",
        r.travel_time_s.get("corridor").unwrap_or(f64::NAN),
        r.mpge.get("corridor").unwrap_or(f64::NAN),
        r.energy_kwh_per_vehicle,
        r.stops_per_vehicle
    )?;
    writeln!(
        out,
        "collisions: {}   CAV bound violations: {} (speed>max {}, speed<min {}, accel>max {}, decel>max {})",
        r.collisions,
        r.constraint_violations,
        r.violations.speed_above_max,
        r.violations.speed_below_min,
        r.violations.accel_above_max,
        r.violations.accel_below_min
    )?;
    let c = &r.controller;
    if r.mode == Mode::Optimal {
        writeln!(
            out,
            "controller: {} plans, {} merge times moved later, {} capped by v_min, {} safety interventions, {} replans, {} entries without a plan",
            c.plans,
            c.merge_times_moved_later,
            c.merge_times_capped_by_v_min,
            c.safety_interventions,
            c.replans,
            c.plan_failures
        )?;
    }
    Ok(())
}

/// Speed-against-distance plots of every measured vehicle, control zones
/// shaded, as SVG and PNG.
mod plot {
    use super::*;
    use plotters::coord::Shift;
    use plotters::prelude::*;

    /// Where a font for labels may be (Debian's fonts-dejavu-core first);
    /// `VRBRIDGE_FONT` overrides. Without one the plots have no text.
    const FONT_CANDIDATES: [&str; 3] = [
        "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
        "/usr/share/fonts/TTF/DejaVuSans.ttf",
        "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    ];

    const WIDTH_PX: u32 = 1200;
    const HEIGHT_PX: u32 = 600;

    /// Registers a font for plot text once; false when none is found.
    fn load_font() -> bool {
        static LOADED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        *LOADED.get_or_init(|| {
            let from_env = std::env::var_os("VRBRIDGE_FONT").map(PathBuf::from);
            let candidates = from_env
                .into_iter()
                .chain(FONT_CANDIDATES.iter().map(PathBuf::from));
            for path in candidates {
                if let Ok(bytes) = std::fs::read(&path) {
                    // plotters keeps fonts for the whole process.
                    let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                    if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
                        .is_ok()
                    {
                        return true;
                    }
                }
            }
            false
        })
    }

    /// Writes `speed-<mode>-seed<N>.svg` and `.png` into `dir`.
    pub(super) fn write(
        dir: &Path,
        r: &SimReport,
        t: &SpeedTraces,
    ) -> anyhow::Result<Vec<PathBuf>> {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let labels = load_font();
        if !labels {
            eprintln!(
                "warning: no font found (install fonts-dejavu-core or set VRBRIDGE_FONT): plots without text"
            );
        }
        let stem = format!("speed-{}-seed{}", r.mode.as_str(), r.seed);
        let title = format!(
            "{} — {} (seed {}): speed profiles of {} test-route vehicles",
            r.scenario,
            r.mode.as_str(),
            r.seed,
            t.vehicles.len()
        );
        let svg = dir.join(format!("{stem}.svg"));
        let png = dir.join(format!("{stem}.png"));
        {
            let root = SVGBackend::new(&svg, (WIDTH_PX, HEIGHT_PX)).into_drawing_area();
            draw(&root, t, &title, labels).with_context(|| format!("drawing {}", svg.display()))?;
        }
        {
            let root = BitMapBackend::new(&png, (WIDTH_PX, HEIGHT_PX)).into_drawing_area();
            draw(&root, t, &title, labels).with_context(|| format!("drawing {}", png.display()))?;
        }
        Ok(vec![svg, png])
    }

    fn draw<DB: DrawingBackend>(
        root: &DrawingArea<DB, Shift>,
        t: &SpeedTraces,
        title: &str,
        labels: bool,
    ) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("{e:?}");
        root.fill(&WHITE).map_err(err)?;
        let v_max = t
            .vehicles
            .iter()
            .flat_map(|v| v.points.iter().map(|p| p[1] as f64))
            .fold(20.0_f64, f64::max)
            .ceil();
        let mut builder = ChartBuilder::on(root);
        builder.margin(15);
        if labels {
            builder
                .caption(title, ("sans-serif", 20))
                .x_label_area_size(45)
                .y_label_area_size(55);
        }
        let mut chart = builder
            .build_cartesian_2d(0.0..t.route_length_m, 0.0..v_max)
            .map_err(err)?;
        // Zones first, under the traces: control zone blue, merging zone orange.
        for z in &t.zones {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [
                        (z.control_zone_start_m, 0.0),
                        (z.merging_zone_start_m, v_max),
                    ],
                    RGBColor(70, 130, 220).mix(0.18).filled(),
                )))
                .map_err(err)?;
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(z.merging_zone_start_m, 0.0), (z.merging_zone_end_m, v_max)],
                    RGBColor(240, 140, 40).mix(0.25).filled(),
                )))
                .map_err(err)?;
        }
        let mut mesh = chart.configure_mesh();
        if labels {
            mesh.x_desc("distance along the test route [m]")
                .y_desc("speed [m/s]");
        } else {
            mesh.x_labels(0).y_labels(0);
        }
        mesh.draw().map_err(err)?;
        for v in &t.vehicles {
            chart
                .draw_series(LineSeries::new(
                    v.points.iter().map(|p| (p[0] as f64, p[1] as f64)),
                    RGBColor(20, 20, 60).mix(0.35).stroke_width(1),
                ))
                .map_err(err)?;
        }
        if labels {
            for z in &t.zones {
                chart
                    .draw_series(std::iter::once(Text::new(
                        z.name.clone(),
                        (z.control_zone_start_m + 3.0, v_max * 0.97),
                        ("sans-serif", 14),
                    )))
                    .map_err(err)?;
            }
        }
        root.present().map_err(err)?;
        Ok(())
    }
}
