//! Every `simulate` run draws itself: `run.svg`, `run.png` and a page `run.html` that refers
//! only to files beside it; `--no-plots` writes none of them; `flexlink plot DIR` draws them
//! again from the CSV and the summary.

use std::path::Path;
use std::process::{Command, Output};

fn flexlink(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_flexlink"))
        .args(args)
        .output()
        .unwrap()
}

fn simulate(scenario: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args: Vec<&std::ffi::OsStr> = vec![
        "simulate".as_ref(),
        scenario.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ];
    args.extend(extra.iter().map(|a| std::ffi::OsStr::new(*a)));
    flexlink(&args)
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    v.sort();
    v
}

/// The values of every `href="..."` and `src="..."` of a page.
fn references(html: &str) -> Vec<String> {
    let mut out = Vec::new();
    for attr in ["href=\"", "src=\""] {
        let mut rest = html;
        while let Some(i) = rest.find(attr) {
            let after = &rest[i + attr.len()..];
            let end = after.find('"').unwrap();
            out.push(after[..end].to_string());
            rest = &after[end..];
        }
    }
    out
}

#[test]
fn a_run_writes_its_figure_and_a_page_that_refers_only_to_files_that_exist() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("s.toml");
    std::fs::write(&f, "name = \"short\"\n[simulation]\nduration = 0.5\n").unwrap();
    let out = dir.path().join("out");
    let o = simulate(&f, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        names(&out),
        [
            "run.html",
            "run.png",
            "run.svg",
            "summary.json",
            "timeseries.csv"
        ]
    );
    let page = std::fs::read_to_string(out.join("run.html")).unwrap();
    let refs = references(&page);
    assert!(refs.len() >= 4, "{refs:?}");
    for r in &refs {
        assert!(
            !r.contains('/') && out.join(r).is_file(),
            "run.html refers to {r}, which is not a file beside it"
        );
    }
    assert!(page.contains("<svg"), "the figure is inline");
    let line = String::from_utf8_lossy(&o.stdout);
    assert!(
        line.contains(" rad, max |u| ")
            && line.contains(" V, TV(u) ")
            && line.contains(" V/s, residual tip RMS "),
        "every number of the summary line has its unit: {line}"
    );
    let png = std::fs::read(out.join("run.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}

#[test]
fn no_plots_writes_the_data_without_figure_or_page() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("s.toml");
    std::fs::write(&f, "[simulation]\nduration = 0.2\n").unwrap();
    let out = dir.path().join("out");
    let o = simulate(&f, &out, &["--no-plots"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(names(&out), ["summary.json", "timeseries.csv"]);
}

/// With every sample in the CSV (`[output] every = 1`), the figure drawn back from the files is
/// the figure of the run, byte for byte: the CSV's numbers round-trip exactly.
#[test]
fn plot_draws_the_same_figure_again_from_the_files() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("s.toml");
    std::fs::write(
        &f,
        "[simulation]\nduration = 0.3\n[output]\nevery = 1\n[control]\nlaw = \"switching-gain\"\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = simulate(&f, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let svg = std::fs::read_to_string(out.join("run.svg")).unwrap();
    let page = std::fs::read_to_string(out.join("run.html")).unwrap();
    std::fs::remove_file(out.join("run.svg")).unwrap();
    let o = flexlink(&["plot".as_ref(), out.as_os_str()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(out.join("run.svg")).unwrap(), svg);
    assert_eq!(std::fs::read_to_string(out.join("run.html")).unwrap(), page);
}

/// The same for a run of the rig's loop, whose figure adds what its controller saw.
#[test]
fn plot_draws_a_rig_run_again_with_its_estimates() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("s.toml");
    std::fs::write(
        &f,
        "[model]\nbasis = \"clamped-free\"\n[plant.model]\nmodes = 4\n\
         [simulation]\nduration = 0.2\nstep = 1e-4\ncontroller_period = 1e-3\n\
         [sensors]\nencoder_counts = 4096\nstrain_gauge = true\nstrain_noise = 1e-6\n\
         [estimator]\nkind = \"kalman\"\n[output]\nevery = 1\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = simulate(&f, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let svg = std::fs::read_to_string(out.join("run.svg")).unwrap();
    assert!(svg.contains("the truth, the encoder and the estimate"));
    std::fs::remove_file(out.join("run.svg")).unwrap();
    let o = flexlink(&["plot".as_ref(), out.as_os_str()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(out.join("run.svg")).unwrap(), svg);
}

#[test]
fn plot_of_a_directory_without_a_run_names_the_missing_file() {
    let dir = tempfile::tempdir().unwrap();
    let o = flexlink(&["plot".as_ref(), dir.path().as_os_str()]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("summary.json"), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    assert_eq!(e.matches("os error 2").count(), 1, "the cause once: {e}");
}

#[test]
fn plot_of_a_missing_directory_or_a_file_names_it() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no-such-run");
    let o = flexlink(&["plot".as_ref(), missing.as_os_str()]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("no-such-run") && !e.contains("summary.json"),
        "{e}"
    );

    let file = dir.path().join("summary.json");
    std::fs::write(&file, "{}").unwrap();
    let o = flexlink(&["plot".as_ref(), file.as_os_str()]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("is a file, not a directory"), "{e}");
}

#[test]
fn plot_names_the_row_and_column_of_a_bad_cell() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("s.toml");
    std::fs::write(&f, "[simulation]\nduration = 0.1\n").unwrap();
    let out = dir.path().join("out");
    assert!(simulate(&f, &out, &["--no-plots"]).status.success());
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let mut lines: Vec<String> = csv.lines().map(String::from).collect();
    let cells: Vec<&str> = lines[3].split(',').collect();
    let mut edited: Vec<String> = cells.iter().map(|c| c.to_string()).collect();
    edited[6] = "oops".into();
    lines[3] = edited.join(",");
    std::fs::write(out.join("timeseries.csv"), lines.join("\n") + "\n").unwrap();
    let o = flexlink(&["plot".as_ref(), out.as_os_str()]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("row 4") && e.contains("`u`") && e.contains("oops"),
        "{e}"
    );
    assert!(
        !out.join("run.svg").exists(),
        "nothing is written on a failure"
    );
}

/// A diverged run says so on its page and in its summary line, where an undefined metric has
/// no unit.
#[test]
fn a_diverged_run_is_marked_as_such() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("s.toml");
    std::fs::write(
        &f,
        "[simulation]\nduration = 3.0\n[plant]\ncoefficient_change = [-0.40, 0.32, -0.20, 0.09, 0.40, 0.40]\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = simulate(&f, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let line = String::from_utf8_lossy(&o.stdout);
    assert!(line.contains("DIVERGED at t = "), "{line}");
    assert!(line.contains("residual tip RMS -\n"), "{line}");
    let page = std::fs::read_to_string(out.join("run.html")).unwrap();
    assert!(
        page.contains("The run diverged at t = "),
        "the page says so"
    );
}

/// A sweep gets a page of its own: `sweep.html` with the plan, the stability rates with their
/// Wilson intervals (as `summary.json` has them) and the figures inline, referring only to
/// files beside it; `--no-plots` writes neither the figures nor the page; `flexlink plot DIR`
/// draws them again, byte for byte.
#[test]
fn a_sweep_writes_its_page_and_plot_draws_it_again() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("s.toml");
    std::fs::write(
        &f,
        "name = \"gain sweep\"\n[simulation]\nduration = 0.3\n\
         [sweep]\nsamples = 3\nseed = 1\n\
         [sweep.parameters]\n\"plant.motor.inertia\" = { uniform = [-0.05, 0.05], relative = true }\n\
         [sweep.grid]\n\"control.gain\" = [0.001, 0.1, 1.0]\n",
    )
    .unwrap();
    let run = |out: &Path, extra: &[&str]| {
        let mut args: Vec<&std::ffi::OsStr> = vec![
            "sweep".as_ref(),
            f.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
        ];
        args.extend(extra.iter().map(|a| std::ffi::OsStr::new(*a)));
        let o = flexlink(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let out = dir.path().join("out");
    run(&out, &[]);
    let page = std::fs::read_to_string(out.join("sweep.html")).unwrap();
    let refs = references(&page);
    assert!(refs.iter().any(|r| r == "grid.png"), "{refs:?}");
    for r in &refs {
        assert!(
            !r.contains('/') && out.join(r).is_file(),
            "sweep.html refers to {r}, which is not a file beside it"
        );
    }
    assert!(page.contains("<svg"), "the figures are inline");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let ci = summary["overall"]["stability_ci95"].as_array().unwrap();
    let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
    // Bounds that differ at one decimal are printed with one, as the sweep's summary line does.
    let (lo, hi) = (format!("{:.1}", 100.0 * lo), format!("{:.1}", 100.0 * hi));
    assert_ne!(lo, hi);
    assert!(page.contains(&format!("{lo}-{hi} %")), "{page}");
    assert!(page.contains("grid point 2: control.gain = 1.0"), "{page}");

    let bare = dir.path().join("bare");
    run(&bare, &["--no-plots"]);
    assert_eq!(names(&bare), ["samples.csv", "shard.json", "summary.json"]);

    let (svg, png) = (
        std::fs::read(out.join("grid.svg")).unwrap(),
        std::fs::read(out.join("grid.png")).unwrap(),
    );
    std::fs::remove_file(out.join("sweep.html")).unwrap();
    std::fs::remove_file(out.join("grid.svg")).unwrap();
    let o = flexlink(&["plot".as_ref(), out.as_os_str()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read_to_string(out.join("sweep.html")).unwrap(),
        page
    );
    assert_eq!(std::fs::read(out.join("grid.svg")).unwrap(), svg);
    assert_eq!(std::fs::read(out.join("grid.png")).unwrap(), png);
    let svg = String::from_utf8(svg).unwrap();
    assert!(
        svg.contains("control.gain [V], log10 scale"),
        "three decades: a log axis"
    );

    // Exactly two decades are drawn on a log axis too.
    std::fs::write(
        &f,
        "[simulation]\nduration = 0.3\n[sweep]\nsamples = 1\n\
         [sweep.grid]\n\"control.gain\" = [0.001, 0.1]\n",
    )
    .unwrap();
    let two = dir.path().join("two");
    run(&two, &[]);
    let svg = std::fs::read_to_string(two.join("grid.svg")).unwrap();
    assert!(
        svg.contains("control.gain [V], log10 scale"),
        "two decades: a log axis"
    );
}
