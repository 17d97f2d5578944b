//! `cutface compare`: group statistics, pairwise tests and failure rates of any cutface table.

use cutface::plot::Format;
use cutface::stats::{compare, CompareConfig};
use cutface::table::Table;
use std::path::PathBuf;
use std::process::ExitCode;

/// Raw arguments of `cutface compare`.
#[derive(clap::Args, Debug)]
pub struct CompareArgs {
    /// The table to compare: scores of photos or rendered faces, or a forces table (CSV).
    pub table: PathBuf,
    /// Column that defines the groups (repeat for several; labels are joined with `/`).
    #[arg(long = "by", value_name = "COLUMN", default_value = "tool")]
    pub by: Vec<String>,
    /// Numeric column to compare (repeatable). Default: ra_c_um, or ra_c_px without calibration.
    #[arg(long = "metric", value_name = "COLUMN")]
    pub metric: Vec<String>,
    /// Group every other group is compared with. Default: the first group in the table.
    #[arg(long, value_name = "GROUP")]
    pub reference: Option<String>,
    /// Compare every pair of groups instead of each group with the reference.
    #[arg(long, conflicts_with = "reference")]
    pub all_pairs: bool,
    /// Compare only the rows where EXPR holds: `COLUMN OP VALUE` clauses joined by `&&`, OP one
    /// of == != < <= > >= (e.g. "h3_oblique == false", "qc == ok"). Repeatable (all must hold).
    #[arg(long = "where", value_name = "EXPR")]
    pub filter: Vec<String>,
    /// Column naming the experimental unit: rows sharing it within a group are averaged into
    /// one sample before testing (`none`: test rows). Default: cut_id; else sample or
    /// cut_index when rows of a group share it as views of one cut (see docs/workbench.md).
    #[arg(long, value_name = "COLUMN|none")]
    pub unit: Option<String>,
    /// Bootstrap resamples per comparison.
    #[arg(long, default_value_t = 10_000)]
    pub resamples: usize,
    /// Seed of the bootstrap.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Write every figure as a CSV table (one row per summary, comparison, rate, …).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Write every figure as JSON.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Box plot of each metric, .png or .svg (repeatable; with several metrics the metric's
    /// name is added to the file name).
    #[arg(long, value_name = "FILE")]
    pub plot: Vec<PathBuf>,
    /// Bar chart of failure rates with Wilson intervals, .png or .svg (repeatable).
    #[arg(long, value_name = "FILE")]
    pub rates_plot: Vec<PathBuf>,
    /// Also write a self-contained HTML report (statistics, failure rates, and the gallery of
    /// the table's overlays from its `overlay` column or `overlays/` beside it) here.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Leave out rows flagged by the section quality checks (`qc = warn: …`), as failed rows
    /// are; without it they are counted per group and kept.
    #[arg(long)]
    pub exclude_qc: bool,
    /// Print nothing on success (outputs are still written).
    #[arg(long, short)]
    pub quiet: bool,
}

/// The resolved command: library configuration plus outputs.
struct Compare {
    table: PathBuf,
    config: CompareConfig,
    out: Option<PathBuf>,
    json: Option<PathBuf>,
    plots: Vec<PathBuf>,
    rates_plots: Vec<PathBuf>,
    report: Option<PathBuf>,
    quiet: bool,
}

impl CompareArgs {
    /// Checks the arguments without touching the file system.
    fn validate(self) -> anyhow::Result<Compare> {
        for p in self.plot.iter().chain(&self.rates_plot) {
            Format::from_path(p)?;
        }
        if let Some(r) = &self.report {
            super::report::check_html(r, "--report")?;
        }
        let config = CompareConfig {
            by: self.by,
            metrics: self.metric,
            reference: self.reference,
            all_pairs: self.all_pairs,
            resamples: self.resamples,
            seed: self.seed,
            filters: self.filter,
            unit: self.unit,
            exclude_qc: self.exclude_qc,
            ..CompareConfig::default()
        };
        for f in &config.filters {
            cutface::stats::RowFilter::parse(f, "--where")?;
        }
        config.validate()?;
        Ok(Compare {
            table: self.table,
            config,
            out: self.out,
            json: self.json,
            plots: self.plot,
            rates_plots: self.rates_plot,
            report: self.report,
            quiet: self.quiet,
        })
    }
}

/// Runs `cutface compare`.
pub fn run(args: CompareArgs) -> anyhow::Result<ExitCode> {
    let c = args.validate()?;
    super::util::protect([c.table.as_path()]);
    let mut outs = vec![
        ("--out", c.out.as_deref()),
        ("--json", c.json.as_deref()),
        ("--report", c.report.as_deref()),
    ];
    outs.extend(c.plots.iter().map(|p| ("--plot", Some(p.as_path()))));
    outs.extend(
        c.rates_plots
            .iter()
            .map(|p| ("--rates-plot", Some(p.as_path()))),
    );
    super::util::check_outputs(&outs)?;
    let table = Table::read_csv(&c.table)?;
    let report = compare(&table, &c.config)?;
    let mut text = report.to_text();
    let mut written = Vec::new();
    if let Some(p) = &c.out {
        report.write_csv(p)?;
        written.push(p.clone());
    }
    if let Some(p) = &c.json {
        report.write_json(p)?;
        written.push(p.clone());
    }
    written.extend(report.write_plots(&c.plots, &c.rates_plots)?);
    if let Some(rp) = &c.report {
        use cutface::report::{load, Hashes, Input};
        let mut hashes = Hashes::default();
        let mut inputs = Vec::new();
        // The compared table: a scores table brings its gallery; any other table (forces) is
        // hashed only.
        match load(&c.table, &mut hashes) {
            Ok(i @ Input::Scores(_)) => inputs.push(i),
            _ => {
                hashes = Hashes::default();
                hashes.read(&c.table)?;
            }
        }
        inputs.push(Input::Compare {
            path: c.table.clone(),
            json: report.to_json(),
        });
        super::report::write_loaded(&inputs, hashes, rp)?;
        written.push(rp.clone());
    }
    if !written.is_empty() {
        text.push('\n');
        for p in written {
            text.push_str(&format!("wrote {}\n", p.display()));
        }
    }
    if !c.quiet {
        print_text(&text)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// Prints to stdout; a closed pipe (`cutface compare … | head`) is not an error.
fn print_text(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}
