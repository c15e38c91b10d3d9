//! The `tempera` program as a user meets it: bad arguments get a message
//! naming the option, renders write their files, Ctrl-C writes what was
//! rendered so far.

use std::path::PathBuf;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};
use tempera::render::settings::{DEFAULT_CHAIN_WEIGHT, DEFAULT_PATH_MOVES, DEFAULT_RECONNECTION};

fn tempera(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tempera"))
        .args(args)
        .output()
        .expect("run tempera")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tempera-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn bad_arguments_are_refused_with_the_option_named() {
    let cases: &[(&[&str], &str)] = &[
        (&["render", "--resolution", "12"], "--resolution"),
        (&["render", "--resolution", "0x5"], "--resolution"),
        (&["render", "--method", "pt", "--spp", "0"], "--spp"),
        (&["render", "--spp", "4"], "--mutations-per-pixel"),
        (&["render", "--method", "pt", "--chains", "4"], "--chains"),
        // Options of one Metropolis method given to another (were ignored).
        (
            &["render", "--method", "mlt", "--levels", "3"],
            "--levels is only for --method remlt",
        ),
        (
            &["render", "--method", "pssmlt", "--swaps", "even-odd"],
            "--swaps is only for",
        ),
        (
            &["render", "--method", "pssmlt", "--max-angle", "0.1"],
            "--max-angle is only for",
        ),
        (&["render", "--swaps", "sometimes"], "--swaps"),
        (
            &["render", "--method", "pssmlt", "--reconnection", "0.5"],
            "--reconnection is only for --method mlt or remlt",
        ),
        (
            &[
                "render",
                "--method",
                "mlt",
                "--path-moves",
                "0",
                "--reconnection",
                "0.5",
            ],
            "--reconnection is only for --space path, or path moves",
        ),
        (
            &["render", "--method", "pt", "--path-moves", "0.5"],
            "--path-moves is only for --method mlt or remlt",
        ),
        (
            &["render", "--method", "pssmlt", "--path-moves", "0.5"],
            "--path-moves is only for --method mlt or remlt",
        ),
        (
            &["render", "--method", "pt", "--caustic", "0.5"],
            "--caustic is only for --method mlt or remlt",
        ),
        (
            &[
                "render",
                "--method",
                "remlt",
                "--path-moves",
                "0",
                "--caustic",
                "0.5",
            ],
            "--caustic is only for --space path, or path moves",
        ),
        (
            &[
                "render",
                "--method",
                "remlt",
                "--reconnection",
                "0.5",
                "--caustic",
                "0.75",
            ],
            "--reconnection 0.5 with --caustic 0.75",
        ),
        (
            &[
                "render",
                "--method",
                "mlt",
                "--space",
                "path",
                "--reconnection",
                "0.6",
                "--caustic",
                "0.5",
            ],
            "--reconnection 0.6 with --caustic 0.5: the two shares of the perturbations add up to more than 1",
        ),
        (
            &[
                "render",
                "--method",
                "mlt",
                "--space",
                "path",
                "--reconnection",
                "2",
            ],
            "--reconnection",
        ),
        (
            &["render", "--method", "mlt", "--estimator", "mixture"],
            "--estimator mixture is only for --method remlt",
        ),
        (
            &[
                "render",
                "--method",
                "pssmlt",
                "--estimator",
                "mixture-combined",
            ],
            "--estimator mixture-combined is only for --method remlt",
        ),
        (
            &[
                "render",
                "--method",
                "remlt",
                "--space",
                "primary",
                "--estimator",
                "mixture-combined",
                "--independent",
                "next-event",
            ],
            "--estimator combined",
        ),
        (
            &["render", "--method", "pt", "--estimator", "combined"],
            "--estimator",
        ),
        // Even the paper's: the path tracer has no estimator to choose.
        (
            &["render", "--method", "pt", "--estimator", "level0"],
            "--estimator",
        ),
        (&["render", "--estimator", "both"], "--estimator"),
        (
            &["render", "--method", "mlt", "--level0-moves", "4"],
            "--level0-moves is only for --method remlt",
        ),
        (&["render", "--level0-moves", "0"], "--level0-moves"),
        (
            &[
                "render",
                "--method",
                "mlt",
                "--space",
                "path",
                "--path-moves",
                "0.3",
            ],
            "--path-moves is only for --space primary",
        ),
        (
            &["render", "--space", "primary", "--path-moves", "1.5"],
            "--path-moves",
        ),
        (
            &["convergence", "--methods", "mlt:path+path-moves=0.3"],
            "path-moves is only for primary",
        ),
        // Light tracing draws large steps of the mlt and remlt chains only.
        (
            &["render", "--method", "pt", "--light-tracing", "0.5"],
            "--light-tracing is only for --method mlt or remlt",
        ),
        (
            &["render", "--method", "pssmlt", "--light-tracing", "0.5"],
            "--light-tracing is only for --method mlt or remlt",
        ),
        (
            &["render", "--method", "mlt", "--light-tracing", "1.5"],
            "'1.5' for '--light-tracing",
        ),
        (
            &["render", "--method", "mlt", "--light-tracing", "1"],
            "paths that see an emitter directly",
        ),
        (
            &["render", "--method", "mlt", "--light-tracing", "-0.1"],
            "'-0.1' for '--light-tracing",
        ),
        (
            &["render", "--method", "mlt", "--light-tracing", "nan"],
            "'nan' for '--light-tracing",
        ),
        (
            &["convergence", "--methods", "pssmlt:light-tracing=0.5"],
            "light-tracing=0.5 is only for mlt, remlt",
        ),
        (
            &["convergence", "--methods", "mlt:light-tracing=1.5"],
            "light-tracing=1.5: give a probability",
        ),
        (
            &["convergence", "--methods", "mlt:light-tracing=0.96"],
            "light-tracing=0.96: give a probability from 0 to 0.95",
        ),
        // The connection technique, likewise; its share and light tracing's
        // leave the camera generator at least 0.05.
        (
            &["render", "--method", "pt", "--bidirectional", "0.3"],
            "--bidirectional is only for --method mlt or remlt",
        ),
        (
            &["render", "--method", "pssmlt", "--bidirectional", "0.3"],
            "--bidirectional is only for --method mlt or remlt",
        ),
        (
            &["render", "--method", "mlt", "--bidirectional", "0.8"],
            "--bidirectional 0.8 with light tracing 0.25: the two shares add up to more than 0.95",
        ),
        (
            &[
                "render",
                "--method",
                "remlt",
                "--light-tracing",
                "0.5",
                "--bidirectional",
                "0.5",
            ],
            "add up to more than 0.95",
        ),
        (
            &["render", "--method", "mlt", "--bidirectional", "nan"],
            "'nan' for '--bidirectional",
        ),
        (
            &["convergence", "--methods", "pt:bidirectional=0.3"],
            "bidirectional=0.3 is only for mlt, remlt",
        ),
        (
            &[
                "convergence",
                "--methods",
                "mlt:light-tracing=0.5+bidirectional=0.5",
            ],
            "add up to more than 0.95",
        ),
        (
            &["convergence", "--methods", "remlt:level0-moves=zero"],
            "level0-moves=zero",
        ),
        (
            &["convergence", "--methods", "pssmlt:level0-moves=4"],
            "level0-moves=4 is only for remlt",
        ),
        // The bootstrap's paths join only the large steps of the combined
        // estimator (docs/method.md §23).
        (
            &["render", "--method", "pt", "--bootstrap-samples", "discard"],
            "--bootstrap-samples is only for the combined estimator",
        ),
        (
            &[
                "render",
                "--method",
                "pssmlt",
                "--bootstrap-samples",
                "splat",
            ],
            "--bootstrap-samples is only for the combined estimator",
        ),
        (
            &[
                "render",
                "--method",
                "mlt",
                "--estimator",
                "level0",
                "--bootstrap-samples",
                "splat",
            ],
            "--bootstrap-samples is only for the combined estimator",
        ),
        (
            &[
                "render",
                "--independent",
                "next-event",
                "--bootstrap-samples",
                "discard",
            ],
            "--bootstrap-samples is only for the combined estimator",
        ),
        (
            &["render", "--method", "remlt", "--bootstrap-samples", "keep"],
            "--bootstrap-samples",
        ),
        (
            &[
                "convergence",
                "--methods",
                "remlt:mixture+bootstrap=discard",
            ],
            "bootstrap=… is only for the combined estimator",
        ),
        (
            &["convergence", "--methods", "pt:bootstrap=splat"],
            "bootstrap=splat is only for pssmlt, mlt, remlt",
        ),
        (&["render", "--perturbation", "huge"], "--perturbation"),
        (&["render", "--space", "vector"], "--space"),
        (
            &["render", "--method", "pssmlt", "--space", "primary"],
            "--space is only for --method mlt or remlt",
        ),
        (
            &[
                "render",
                "--space",
                "primary",
                "--perturbation",
                "per-vertex",
            ],
            "--perturbation is only for --space path",
        ),
        (
            &["render", "--space", "primary", "--max-angle", "0.1"],
            "--max-angle is only for --space path",
        ),
        (
            &["convergence", "--methods", "pssmlt:primary"],
            "primary is only for mlt, remlt",
        ),
        (
            &["convergence", "--methods", "pt:mixture"],
            "mixture is only for remlt",
        ),
        (
            &["convergence", "--methods", "remlt:fast"],
            "unknown part \"fast\"",
        ),
        (&["convergence", "--methods", "mlt2"], "is not a method"),
        (
            &[
                "render",
                "--method",
                "pssmlt",
                "--perturbation",
                "per-vertex",
            ],
            "--perturbation is only for",
        ),
        (
            &["render", "--method", "pt", "--perturbation", "level-angle"],
            "--perturbation",
        ),
        (
            &[
                "render",
                "--space",
                "path",
                "--perturbation",
                "per-vertex",
                "--max-angle",
                "0.1",
            ],
            "--max-angle is only for --perturbation level-angle",
        ),
        // Primary sample space is the default: the path-space chains'
        // options ask for it by name.
        (
            &["render", "--perturbation", "level-angle"],
            "--perturbation is only for --space path",
        ),
        // A NaN exposure gave a black preview; -inf was read as a flag.
        (&["render", "--exposure", "nan"], "--exposure"),
        (&["render", "--exposure", "-inf"], "finite number of stops"),
        (
            &["compare", "a.exr", "b.exr", "--exposure", "inf"],
            "--exposure",
        ),
        (&["render", "--levels", "0"], "--levels"),
        (&["render", "--levels", "many"], "--levels"),
        (
            &["render", "--levels", "feedback:1.5"],
            "must be a number between 0 and 1",
        ),
        (
            &["render", "--levels", "feedback:"],
            "must be a number between 0 and 1",
        ),
        (&["render", "--levels", "feedbackish"], "`feedback:RATE`"),
        (
            &["render", "--levels", "bright:0"],
            "the share of b_0 of `bright:SHARE` must be a number between 0 and 1",
        ),
        (&["render", "--levels", "brighter"], "`bright:SHARE`"),
        (
            &["render", "--levels", "blend:0.4,0.2"],
            "the weights of `blend:` must not decrease",
        ),
        (
            &["render", "--levels", "blend:0.3,x"],
            "weight 2 (\"x\") of `blend:W1/W2/..` must be a number in (0, 1]",
        ),
        (
            &["render", "--levels", "auto:0"],
            "the most levels of `auto:N` must be a number from 1 to 24",
        ),
        // The paper's ladder named explicitly is still an option mlt lacks.
        (
            &["render", "--method", "mlt", "--levels", "auto"],
            "--levels is only for --method remlt",
        ),
        (
            &["render", "--method", "mlt", "--levels", "feedback"],
            "--levels is only for --method remlt",
        ),
        (&["render", "--max-angle", "4"], "--max-angle"),
        (&["render", "--max-length", "40"], "--max-length"),
        (&["render", "--time", "-3"], "--time"),
        (&["render", "--threads", "0"], "--threads"),
        (&["render", "--spp", "4", "--time", "2"], "--time"),
        (&["render", "-o", "out.png"], "-o"),
        (&["render", "-o", "/no/such/dir/out.exr"], "/no/such/dir"),
        (&["render", "--png", "x.exr"], "--png"),
        (&["render", "no-such-scene.toml"], "no-such-scene.toml"),
        (&["compare", "a.exr"], "TEST"),
        (
            &["compare", "missing-ref.exr", "missing-test.exr"],
            "missing-ref.exr",
        ),
    ];
    for (args, needle) in cases {
        let o = tempera(args);
        assert!(!o.status.success(), "{args:?} should fail");
        let e = stderr(&o);
        assert!(
            e.contains(needle),
            "{args:?}: message should name {needle:?}, got:\n{e}"
        );
        assert!(!e.contains("panicked"), "{args:?} panicked:\n{e}");
    }
}

#[test]
fn render_writes_exr_and_png_and_compare_reads_them() {
    let dir = scratch("render");
    let exr = dir.join("a.exr");
    let png = dir.join("a.png");
    let o = tempera(&[
        "render",
        "--method",
        "pt",
        "--spp",
        "2",
        "--resolution",
        "24x16",
        "--threads",
        "2",
        "-o",
        exr.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The statistics are the result (stdout), the rest diagnostics (stderr).
    let (out, e) = (String::from_utf8_lossy(&o.stdout), stderr(&o));
    assert!(
        out.contains("paths/s") && !e.contains("paths/s"),
        "{out}\n{e}"
    );
    assert!(e.contains("rendering ") && e.contains("wrote "), "{e}");
    assert!(
        !out.contains("rendering ") && !out.contains("wrote "),
        "{out}"
    );
    assert!(std::fs::metadata(&png).unwrap().len() > 0);
    let o = tempera(&["compare", exr.to_str().unwrap(), exr.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("relMSE") && out.contains("overall"), "{out}");
    // Where the error sits: an image against itself has none anywhere.
    let o = tempera(&[
        "compare",
        "--worst",
        "3",
        exr.to_str().unwrap(),
        exr.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("the 3 worst pixels hold 0.0% of the relMSE"),
        "{out}"
    );
    let rows = out.lines().filter(|l| {
        let w: Vec<&str> = l.split_whitespace().collect();
        w.len() == 5 && w[0].parse::<u32>().is_ok() && w[4] != "test/ref"
    });
    assert_eq!(rows.count(), 3, "{out}");
    let o = tempera(&["compare", "--worst", "0", "a.exr", "b.exr"]);
    assert!(
        !o.status.success() && stderr(&o).contains("--worst"),
        "{}",
        stderr(&o)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn metropolis_methods_render_and_report() {
    let dir = scratch("metropolis");
    for variant in [
        "remlt",
        "mlt",
        "pssmlt",
        "remlt --estimator mixture",
        "mlt --space primary",
        "remlt --space primary",
        "remlt --space primary --estimator mixture --swaps even-odd",
        "remlt --levels feedback:0.25",
        "remlt --levels auto",
        "remlt --level0-moves 8 --estimator mixture",
        "remlt --estimator mixture-combined --level0-moves 4",
        "remlt --space primary --estimator mixture-combined --path-moves 0.3",
        "mlt --space path --reconnection 0.5",
        "remlt --space primary --path-moves 0.3 --reconnection 1",
        "mlt --space path --caustic 0.5",
        "remlt --space primary --path-moves 0.3 --reconnection 0.5 --caustic 0.5",
        "mlt --space primary --path-moves 0.3",
        "mlt --path-moves 0",
        "remlt --reconnection 0",
        "mlt --caustic 0.25",
        "mlt --light-tracing 0.5",
        "remlt --light-tracing 0.5",
        "mlt --light-tracing 0",
        "remlt --space primary --path-moves 0.3 --light-tracing 0.5",
        "mlt --bidirectional 0.3",
        "remlt --space path --bidirectional 0.3",
        "pssmlt --estimator combined",
        "mlt --estimator combined",
        "mlt --space path --estimator combined",
        "remlt --estimator combined --space path",
        "mlt --estimator level0",
        "remlt --estimator level0",
        "mlt --bootstrap-samples discard",
        "pssmlt --estimator combined --bootstrap-samples discard",
        "mlt --chain-weight 0.5",
        "remlt --chain-weight 1",
    ] {
        let mut words = variant.split(' ');
        let method = words.next().unwrap();
        let name = variant.replace(' ', "");
        let exr = dir.join(format!("{name}.exr"));
        let json = dir.join(format!("{name}.json"));
        let mut args = vec!["render", "--method", method];
        args.extend(words);
        args.extend([
            "--mutations-per-pixel",
            "4",
            "--resolution",
            "24x16",
            "--chains",
            "4",
            "-o",
            exr.to_str().unwrap(),
            "--stats-json",
            json.to_str().unwrap(),
        ]);
        let o = tempera(&args);
        assert!(o.status.success(), "{method}: {}", stderr(&o));
        let e = String::from_utf8_lossy(&o.stdout);
        assert!(e.contains("b = ") && e.contains("rate"), "{method}: {e}");
        assert!(!stderr(&o).contains("b = "), "{method}: {}", stderr(&o));
        // The header says the light-tracing share when there is one: the
        // path-space chains' default, or the one given.
        let light = if variant.contains("--light-tracing") {
            variant.rsplit(' ').next().filter(|q| *q != "0")
        } else if method != "pssmlt" {
            Some("0.25")
        } else {
            None
        };
        let header = stderr(&o);
        match light {
            Some(q) => assert!(
                header.contains(&format!("max length 16, light tracing {q}")),
                "{variant}: {header}"
            ),
            None => assert!(!header.contains("light tracing"), "{variant}: {header}"),
        }
        // And the estimator when it is not the paper's: mlt and remlt
        // combine their large steps with the chain by default, at
        // probability 0.5 (pssmlt keeps its own).
        let chains = method == "mlt" || method == "remlt";
        let every_level = variant.contains("mixture-combined");
        let combined = (variant.contains("combined") && !every_level)
            || (chains && !variant.contains("--estimator"));
        // The bootstrap's paths join the large steps unless discarded
        // (docs/method.md §23), and the summary says how many.
        let pool = combined && !variant.contains("--bootstrap-samples discard");
        let with_pool = "large steps and the bootstrap's paths combined with the chain";
        assert_eq!(
            header.contains("large steps combined with the chain") || header.contains(with_pool),
            combined,
            "{variant}: {header}"
        );
        assert_eq!(header.contains(with_pool), pool, "{variant}: {header}");
        assert_eq!(
            e.contains("bootstrap's first") && e.contains("paths are in the picture too"),
            pool,
            "{variant}: {e}"
        );
        // Path moves and reconnection by their defaults
        // (host/src/render/settings.rs) or as given.
        let given = |option: &str| {
            variant
                .split(option)
                .nth(1)
                .and_then(|rest| rest.split_whitespace().next())
                .map(|v| v.parse::<f32>().unwrap())
        };
        let caustic = given(" --caustic ").unwrap_or(0.0);
        let path_space = variant.contains("--space path");
        let path_moves = given(" --path-moves ").unwrap_or(if chains && !path_space {
            DEFAULT_PATH_MOVES
        } else {
            0.0
        });
        let reconnection =
            given(" --reconnection ").unwrap_or(if chains && (path_space || path_moves > 0.0) {
                DEFAULT_RECONNECTION.min(1.0 - caustic)
            } else {
                0.0
            });
        for (what, share) in [
            (", path moves ", path_moves),
            (", reconnection ", reconnection),
        ] {
            if share > 0.0 {
                assert!(
                    header.contains(&format!("{what}{share}")),
                    "{variant}: {header}"
                );
            } else {
                assert!(!header.contains(what), "{variant}: {header}");
            }
        }
        assert_eq!(
            header.contains(", caustic perturbations "),
            variant.contains("--caustic"),
            "{variant}: {header}"
        );
        assert_eq!(
            header.contains("mixture estimator with every level's large steps"),
            every_level,
            "{variant}: {header}"
        );
        assert_eq!(
            header.contains("large-step probability 0.5"),
            chains && (combined || every_level),
            "{variant}: {header}"
        );
        // A chain step counts as DEFAULT_CHAIN_WEIGHT of a large step where
        // primary-space chains combine their large steps (docs/method.md
        // §24), else as one, which the header leaves unsaid.
        let chain_weight = given(" --chain-weight ").unwrap_or(
            if chains && combined && !path_space && !variant.contains("next-event") {
                DEFAULT_CHAIN_WEIGHT
            } else {
                1.0
            },
        );
        if chain_weight != 1.0 {
            assert!(
                header.contains(&format!(", chain weight {chain_weight}")),
                "{variant}: {header}"
            );
        } else {
            assert!(!header.contains("chain weight"), "{variant}: {header}");
        }
        let j = std::fs::read_to_string(&json).unwrap();
        assert!(j.contains(&format!("\"method\": \"{method}\"")), "{j}");
        if method == "remlt" {
            assert!(e.contains("0<->1") && e.contains("round trips"), "{e}");
            assert!(e.contains("per second"), "{e}");
        }
        // The mixture estimator's weights are every level's b_k: printed
        // and in the JSON, with standard errors; the paper's has none.
        let mixture = variant.contains("mixture");
        assert_eq!(e.contains("b_k"), mixture, "{variant}: {e}");
        let v: serde_json::Value = serde_json::from_str(&j).unwrap();
        let levels = v["levels"].as_array().unwrap();
        // The paper's scene (n_M = 1000): the paper's rule gives 10 levels,
        // the default caps them at 3 between the same ends.
        if method == "remlt" && !variant.contains("feedback") {
            let want = if variant.contains("--levels auto") {
                10
            } else {
                3
            };
            assert_eq!(levels.len(), want, "{variant}: {j}");
        }
        for level in levels {
            assert_eq!(level.get("b").is_some(), mixture, "{variant}: {j}");
            if mixture {
                assert!(level["b"]["mean"].as_f64().unwrap() > 0.0, "{j}");
                assert!(level["b"]["standard_error"].as_f64().unwrap() > 0.0, "{j}");
            }
        }
        // The ladder chosen by feedback is the one rendered on, in the
        // summary and the JSON; the other ladders report no warm-up.
        let feedback = &v["ladder_feedback"];
        if variant.contains("feedback") {
            assert!(
                e.contains("ladder by feedback (glossy swap target 0.250)"),
                "{e}"
            );
            assert!(e.contains("chose "), "{e}");
            let chosen = feedback["chosen"].as_array().unwrap();
            assert_eq!(chosen.len(), levels.len(), "{j}");
            for (n, level) in chosen.iter().zip(levels) {
                assert_eq!(n.as_f64(), level["glossiness"].as_f64(), "{j}");
            }
            assert!(feedback["sweeps"].as_u64().unwrap() > 0, "{j}");
            let measured = feedback["glossy_swaps"].as_array().unwrap();
            assert!(measured.iter().all(|g| g["attempts"].as_u64().unwrap() > 0));
        } else {
            assert!(feedback.is_null(), "{variant}: {j}");
            assert!(!e.contains("ladder by feedback"), "{variant}: {e}");
        }
        let image = tempera::image::io::read_image(&exr).unwrap();
        assert!(image.channel_means()[1] > 0.0);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Sends `signal` (a name such as TERM) to `child`.
fn signal_child(child: &std::process::Child, signal: &str) {
    let status = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
}

/// Waits for `child` to exit; fails the test if it has not within 20 s.
fn exit_within_20_s(child: &mut std::process::Child, what: &str) -> std::process::ExitStatus {
    let start = Instant::now();
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s;
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "did not stop: {what}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Starts a 60 s render, sends `signals` (with `gap` between them) after
/// 1.5 s, and returns its exit status, its stderr and the image it wrote
/// (if any).
fn interrupted_render(
    name: &str,
    signals: &[&str],
    gap: Duration,
) -> (Option<i32>, String, Option<tempera::image::Image>) {
    let dir = scratch(name);
    let exr = dir.join("partial.exr");
    let mut child = Command::new(env!("CARGO_BIN_EXE_tempera"))
        .args([
            "render",
            "--time",
            "60",
            "--resolution",
            "32x32",
            "-o",
            exr.to_str().unwrap(),
        ])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    for (i, signal) in signals.iter().enumerate() {
        if i > 0 {
            std::thread::sleep(gap);
        }
        signal_child(&child, signal);
    }
    let status = exit_within_20_s(&mut child, &format!("after {signals:?}"));
    let mut err = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
    let image = tempera::image::io::read_image(&exr).ok();
    std::fs::remove_dir_all(&dir).unwrap();
    (status.code(), err, image)
}

fn assert_partial_image(image: Option<tempera::image::Image>, what: &str) {
    let image = image.unwrap_or_else(|| panic!("{what}: no image written"));
    assert_eq!((image.width, image.height), (32, 32));
    assert!(
        image.channel_means()[0] > 0.0,
        "{what}: the partial image should not be black"
    );
}

/// A mistake in the command line exits with status 2, the argument
/// parser's and the program's own alike (`--spp` with a Metropolis method, a
/// wrong `-o` extension used to exit 1); a failure at run time exits 1.
#[test]
fn usage_errors_exit_2_and_runtime_failures_1() {
    let cases: &[(&[&str], i32)] = &[
        (&["render", "--resolution", "12"], 2),
        (&["render", "--spp", "4"], 2),
        (&["render", "-o", "out.png"], 2),
        (&["render", "--method", "mlt", "--levels", "3"], 2),
        (&["render", "--levels", "feedback:0"], 2),
        (&["render", "--max-length", "40"], 2),
        (&["render", "--method", "pt", "--chains", "4"], 2),
        (&["render", "-o", "x.exr", "--stats-json", "x.exr"], 2),
        (&["render", "no-such-scene.toml"], 1),
        (&["compare", "missing-ref.exr", "missing-test.exr"], 1),
    ];
    for (args, code) in cases {
        let o = tempera(args);
        assert_eq!(o.status.code(), Some(*code), "{args:?}:\n{}", stderr(&o));
    }
}

/// Outputs that could not be written are refused before anything is
/// rendered, naming the option: inside an unwritable directory (the render
/// used to be lost at the end), naming a directory (it used to fail at the
/// end and leave a stray temporary file), or two outputs naming one file
/// (`--stats-json` used to overwrite the EXR and say "wrote …exr").
#[test]
fn unwritable_or_clashing_outputs_are_refused_up_front() {
    let dir = scratch("outputs");
    let existing = dir.join("kept.exr");
    std::fs::write(&existing, b"an image the user keeps").unwrap();
    let as_dir = dir.join("folder.exr");
    std::fs::create_dir_all(&as_dir).unwrap();
    let png_dir = dir.join("folder.png");
    std::fs::create_dir_all(&png_dir).unwrap();
    let (e, k, a, p) = (
        existing.to_str().unwrap(),
        dir.join("new.exr"),
        as_dir.to_str().unwrap(),
        png_dir.to_str().unwrap(),
    );
    let k = k.to_str().unwrap();
    let same_via_dot = format!("{}/./kept.exr", dir.display());
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["-o", "/proc/tempera-test.exr"],
            "-o /proc/tempera-test.exr: cannot be written",
        ),
        (vec!["-o", a], "it is a directory"),
        (vec!["-o", k, "--png", p], "--png"),
        (vec!["-o", e, "--stats-json", e], "--stats-json both name"),
        (
            vec!["-o", e, "--stats-json", &same_via_dot],
            "each output needs a file of its own",
        ),
    ];
    for (outputs, needle) in cases {
        let mut args = vec![
            "render",
            "--mutations-per-pixel",
            "1",
            "--resolution",
            "8x8",
        ];
        args.extend(outputs.iter().copied());
        let start = Instant::now();
        let o = tempera(&args);
        assert!(!o.status.success(), "{args:?} should fail");
        let err = stderr(&o);
        assert!(
            err.contains(needle),
            "{args:?}: expected {needle:?} in:\n{err}"
        );
        assert!(
            !err.contains("rendering"),
            "{args:?} rendered first:\n{err}"
        );
        assert!(start.elapsed() < Duration::from_secs(5));
    }
    assert_eq!(
        std::fs::read(&existing).unwrap(),
        b"an image the user keeps"
    );
    let stray: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("tmp") || n.contains("write-test"))
        .collect();
    assert!(stray.is_empty(), "stray files: {stray:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The bootstrap counts toward --time: a 1 s budget with 3000 chains on an
/// 8×8 image used to run 8.7 s (every chain bootstrapped 4096 paths first).
#[test]
fn the_bootstrap_keeps_to_the_time_budget() {
    let dir = scratch("budget");
    let out = dir.join("x.exr");
    let start = Instant::now();
    let o = tempera(&[
        "render",
        "--time",
        "1",
        "--chains",
        "3000",
        "--resolution",
        "8x8",
        "-o",
        out.to_str().unwrap(),
    ]);
    let took = start.elapsed();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(took < Duration::from_secs(4), "a 1 s render took {took:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A mutation budget is kept to within one replica sweep, however many
/// ensembles share it: split in moves, each of remlt's 1024 default
/// ensembles rounded its share up to a sweep of R = 36 level-0 moves, and
/// 2 mutations per pixel at 16×16 made 36 864 instead of 512.
#[test]
fn a_mutation_budget_is_kept_to_one_sweep() {
    let dir = scratch("mutations");
    let (out, json) = (dir.join("x.exr"), dir.join("x.json"));
    for (method, want) in [("remlt", 512u64.div_ceil(36) * 36), ("mlt", 512)] {
        let o = tempera(&[
            "render",
            "--method",
            method,
            "--mutations-per-pixel",
            "2",
            "--resolution",
            "16x16",
            "--bootstrap",
            "4000",
            "-o",
            out.to_str().unwrap(),
            "--stats-json",
            json.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{method}: {}", stderr(&o));
        let j = std::fs::read_to_string(&json).unwrap();
        let v: serde_json::Value = serde_json::from_str(&j).unwrap();
        assert_eq!(v["mutations"].as_u64(), Some(want), "{method}: {j}");
        std::fs::remove_file(&out).unwrap();
        std::fs::remove_file(&json).unwrap();
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Results on a closed pipe (`tempera compare … | head -0`) end quietly;
/// on a full device they are an error; neither panics (both used to: exit
/// 101). A reference with a NaN pixel or black everywhere is refused
/// instead of printing NaN and exiting 0.
#[test]
fn output_failures_and_unusable_references_are_handled() {
    use tempera::image::{Image, io};
    let dir = scratch("stdout");
    let (good, nan, black) = (
        dir.join("good.exr"),
        dir.join("nan.exr"),
        dir.join("black.exr"),
    );
    let mut image = Image::new(4, 4);
    image
        .pixels
        .iter_mut()
        .for_each(|p| *p = [0.5, 0.25, 0.125]);
    io::write_exr(&good, &image).unwrap();
    image.pixels[5] = [f32::NAN, 0.0, 0.0];
    io::write_exr(&nan, &image).unwrap();
    io::write_exr(&black, &Image::new(4, 4)).unwrap();
    let compare =
        |r: &PathBuf, t: &PathBuf| tempera(&["compare", r.to_str().unwrap(), t.to_str().unwrap()]);
    let o = compare(&nan, &good);
    assert!(
        !o.status.success() && stderr(&o).contains("not finite"),
        "{}",
        stderr(&o)
    );
    let o = compare(&black, &good);
    assert!(
        !o.status.success() && stderr(&o).contains("black everywhere"),
        "{}",
        stderr(&o)
    );
    assert!(
        compare(&good, &nan).status.success(),
        "a NaN in the test image is counted, not fatal"
    );
    // A closed pipe: the reader exits before the table is written.
    let mut child = Command::new(env!("CARGO_BIN_EXE_tempera"))
        .args(["compare", good.to_str().unwrap(), good.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    assert!(
        o.status.success(),
        "broken pipe: {:?}\n{}",
        o.status,
        stderr(&o)
    );
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    if std::path::Path::new("/dev/full").exists() {
        let full = std::fs::File::create("/dev/full").unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_tempera"))
            .args(["compare", good.to_str().unwrap(), good.to_str().unwrap()])
            .stdout(full)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert!(stderr(&o).contains("standard output"), "{}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Ctrl-C, and SIGTERM (what Slurm, Kubernetes and systemd send before
/// they kill a job) alike, write the image rendered so far and exit 130.
#[test]
fn interrupt_writes_the_image_so_far() {
    for signal in ["INT", "TERM"] {
        let (code, err, image) =
            interrupted_render(&format!("interrupt-{signal}"), &[signal], Duration::ZERO);
        assert_eq!(code, Some(130), "SIG{signal}:\n{err}");
        assert_partial_image(image, &format!("SIG{signal}"));
    }
}

/// `timeout -s INT` signals the child and then its process group: two
/// interrupts at once are one request, and the image is still written (a
/// second interrupt more than a second after the first, before the writing
/// starts, aborts with 131).
#[test]
fn two_interrupts_at_once_still_write_the_image() {
    let (code, err, image) =
        interrupted_render("interrupt-twice", &["INT", "INT"], Duration::from_millis(5));
    assert_eq!(code, Some(130), "{err}");
    assert_partial_image(image, "two interrupts at once");
}

/// `tempera convergence --quick` runs the whole benchmark pipeline on tiny
/// images: every scene and method appears in the CSV and the table, and the
/// plots and crops are written, and every run names the --seed it rendered
/// with. (A smoke test: it checks no speed.)
#[test]
fn convergence_quick_writes_every_output() {
    let dir = scratch("convergence");
    let out = dir.join("out");
    let o = tempera(&[
        "convergence",
        "--quick",
        "--first-seed",
        "2000",
        "--scenes",
        "cornell,paper",
        "--out",
        out.to_str().unwrap(),
        "--references",
        dir.join("refs").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 1 + 2 * 4 * 2, "{csv}");
    for line in &lines[1..] {
        let fields: Vec<&str> = line.split(',').collect();
        assert_eq!(fields.len(), 13, "{line}");
        let rel_mse: f64 = fields[5].parse().unwrap();
        assert!(rel_mse.is_finite() && rel_mse >= 0.0, "{line}");
        assert_eq!((fields[3], fields[12]), ("0", "2000"), "{line}");
    }
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    assert!(table.contains("1 seed, --seed 2000-2000;"), "{table}");
    for method in ["pt", "pssmlt", "mlt", "remlt"] {
        assert!(table.contains(&format!("| {method} |")), "{table}");
    }
    for scene in ["cornell", "paper"] {
        assert!(out.join(format!("relmse-{scene}.svg")).exists());
        assert!(out.join(format!("crop-{scene}-reference.png")).exists());
        assert!(out.join(format!("crop-{scene}-remlt.png")).exists());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A benchmark whose reference cannot be made 10× more converged than its
/// runs within --reference-max-time fails, and says so, but keeps the
/// finished runs' images (their time was spent): here a 0.2 s reference
/// cannot judge a 0.3 s path-traced run.
#[test]
fn convergence_keeps_the_runs_a_short_reference_cannot_judge() {
    let dir = scratch("convergence-short-reference");
    let out = dir.join("out");
    let o = tempera(&[
        "convergence",
        "--scenes",
        "cornell",
        "--methods",
        "pt,mlt",
        "--budgets",
        "0.3",
        "--seeds",
        "2",
        "--first-seed",
        "40",
        "--resolution",
        "16x16",
        "--reference-time",
        "0.2",
        "--reference-max-time",
        "0.3",
        "--out",
        out.to_str().unwrap(),
        "--references",
        dir.join("refs").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(
        err.contains("10× needed") && err.contains("unjudged-cornell"),
        "{err}"
    );
    for run in [
        "pt-0.3s-seed40",
        "pt-0.3s-seed41",
        "mlt-0.3s-seed40",
        "mlt-0.3s-seed41",
    ] {
        let image = out.join("unjudged-cornell").join(format!("{run}.exr"));
        assert!(image.exists(), "{run}: {err}");
        // Each is an image `tempera compare` takes.
        let c = tempera(&[
            "compare",
            dir.join("refs/cornell-16x16.exr").to_str().unwrap(),
            image.to_str().unwrap(),
        ]);
        assert!(c.status.success(), "{}", stderr(&c));
    }
    assert!(
        !out.join("runs.csv").exists() || {
            let csv = std::fs::read_to_string(out.join("runs.csv")).unwrap();
            csv.lines().count() == 1
        }
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// SIGTERM while the benchmark extends a reference stops it at once (the
/// judging loop used to start the next extension, which the stop flag
/// ended at once, forever), keeps the reference's samples so far and the
/// finished runs' images.
#[test]
fn convergence_stops_while_extending_its_reference() {
    use std::io::BufRead as _;
    let dir = scratch("convergence-interrupted");
    let out = dir.join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_tempera"))
        .args([
            "convergence",
            "--scenes",
            "cornell",
            "--methods",
            "pt",
            "--budgets",
            "0.3",
            "--seeds",
            "1",
            "--resolution",
            "16x16",
            "--reference-time",
            "0.2",
            "--reference-max-time",
            "600",
            "--out",
            out.to_str().unwrap(),
            "--references",
            dir.join("refs").to_str().unwrap(),
        ])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
        {
            let _ = tx.send(line);
        }
    });
    let mut lines = Vec::new();
    while !lines
        .iter()
        .any(|l: &String| l.contains("extending the reference"))
    {
        lines.push(
            rx.recv_timeout(Duration::from_secs(60))
                .unwrap_or_else(|_| panic!("no extension began: {lines:?}")),
        );
    }
    signal_child(&child, "TERM");
    let status = exit_within_20_s(&mut child, &format!("{lines:?}"));
    lines.extend(rx.try_iter());
    let text = lines.join("\n");
    assert!(!status.success(), "{text}");
    let extensions = lines.iter().filter(|l| l.contains("extending")).count();
    assert_eq!(extensions, 1, "{text}");
    assert!(text.contains("unjudged-cornell"), "{text}");
    assert!(
        out.join("unjudged-cornell/pt-0.3s-seed1000.exr").exists(),
        "{text}"
    );
    assert!(dir.join("refs/cornell-16x16.exr").exists(), "{text}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The convergence command takes `light-tracing=Q` as a part of mlt's and
/// remlt's variants (path space). With --shards it prints the reference
/// commands and stops, so the variants are parsed and nothing is rendered.
#[test]
fn convergence_takes_light_tracing_variants() {
    let dir = scratch("convergence-light");
    let refs = dir.join("refs");
    let o = tempera(&[
        "convergence",
        "--quick",
        "--scenes",
        "cornell",
        "--methods",
        "mlt:light-tracing=0.5,remlt:mixture+light-tracing=0.5,remlt:path+light-tracing=0,\
         remlt:primary+light-tracing=0.5",
        "--shards",
        "2",
        "--references",
        refs.to_str().unwrap(),
        "--out",
        dir.join("out").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("--shard 0/2"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A reference extended in a second call keeps its samples and adds new
/// streams; a reference of another scene is not extended.
#[test]
fn reference_resumes_and_refuses_another_scene() {
    let dir = scratch("reference");
    let exr = dir.join("ref.exr");
    let run = |scene: &str| {
        tempera(&[
            "reference",
            scene,
            "--resolution",
            "16x16",
            "--time",
            "0.3",
            "-o",
            exr.to_str().unwrap(),
        ])
    };
    let o = run("cornell");
    assert!(o.status.success(), "{}", stderr(&o));
    // Its result line on stdout, like every command's result.
    let result = String::from_utf8_lossy(&o.stdout);
    assert!(
        result.contains("samples per pixel") && result.contains("estimated relMSE"),
        "{result}"
    );
    assert!(!stderr(&o).contains("samples per pixel"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("light-carrying"), "{}", stderr(&o));
    let first = tempera::bench::reference::read_info(&exr).unwrap();
    assert!(first.min_samples_per_pixel > 0);
    assert!(run("cornell").status.success());
    let second = tempera::bench::reference::read_info(&exr).unwrap();
    assert!(second.min_samples_per_pixel > first.min_samples_per_pixel);
    assert!(second.next_pass > first.next_pass);
    assert!(second.estimated_rel_mse < first.estimated_rel_mse);
    let o = run("paper");
    assert!(!o.status.success());
    assert!(stderr(&o).contains("refusing to extend"), "{}", stderr(&o));
    // The same file name with other content (the light made 10× brighter)
    // is another scene: it used to be mixed into the same reference.
    let file = dir.join("room.toml");
    let text = tempera::scene::load::BUILTIN_SCENES
        .iter()
        .find(|(n, _)| *n == "cornell")
        .unwrap()
        .1;
    std::fs::write(&file, text).unwrap();
    let exr2 = dir.join("room.exr");
    let run_file = || {
        tempera(&[
            "reference",
            file.to_str().unwrap(),
            "--resolution",
            "16x16",
            "--time",
            "0.3",
            "-o",
            exr2.to_str().unwrap(),
        ])
    };
    assert!(run_file().status.success());
    assert!(run_file().status.success(), "the unchanged file extends");
    let edited = {
        let at = text.find("emission").expect("cornell has an emitter");
        let line_end = at + text[at..].find('\n').unwrap();
        let line = &text[at..line_end];
        let values: Vec<f32> = line[line.find('[').unwrap() + 1..line.find(']').unwrap()]
            .split(',')
            .map(|v| v.trim().parse().unwrap())
            .collect();
        let scaled: Vec<String> = values.iter().map(|v| format!("{}", v * 10.0)).collect();
        format!(
            "{}emission = [{}]{}",
            &text[..at],
            scaled.join(", "),
            &text[line_end..]
        )
    };
    std::fs::write(&file, edited).unwrap();
    let o = run_file();
    assert!(
        !o.status.success(),
        "an edited scene extended the reference"
    );
    assert!(
        stderr(&o).contains("its content is now different"),
        "{}",
        stderr(&o)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Without a scene argument the built-in default is rendered, even when the
/// working directory holds a file or directory of that name (`mkdir paper;
/// tempera render -o paper/x.exr` used to fail on the directory).
#[test]
fn the_default_scene_is_never_a_file() {
    let dir = scratch("default-scene");
    std::fs::create_dir_all(dir.join("paper")).unwrap();
    std::fs::create_dir_all(dir.join("cornell-sphere")).unwrap();
    for args in [
        &[
            "render",
            "--method",
            "pt",
            "--spp",
            "1",
            "--resolution",
            "8x8",
            "-o",
            "paper/x.exr",
        ][..],
        &[
            "bench",
            "--seconds",
            "0.2",
            "--threads",
            "1",
            "--resolution",
            "8x8",
        ][..],
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_tempera"))
            .args(args)
            .current_dir(&dir)
            .output()
            .unwrap();
        assert!(o.status.success(), "{args:?}:\n{}", stderr(&o));
    }
    assert!(dir.join("paper/x.exr").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn scenes_are_files_or_built_in_names() {
    let dir = scratch("names");
    let out = dir.join("cornell.exr");
    let o = tempera(&[
        "render",
        "cornell",
        "--method",
        "pt",
        "--spp",
        "1",
        "--resolution",
        "8x8",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("rendering cornell"), "{}", stderr(&o));
    assert!(
        stderr(&o).contains(", 1 sample per pixel,"),
        "{}",
        stderr(&o)
    );
    assert!(out.exists());

    // A file of a built-in's name wins over the built-in: this one is broken,
    // so the error proves the file was read.
    let file = dir.join("paper");
    std::fs::write(&file, "[camera]\nfov = \"wide\"\n").unwrap();
    let o = tempera(&[
        "render",
        file.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains(&format!("{}:2", file.display())),
        "{}",
        stderr(&o)
    );

    // Neither a file nor a built-in: the message names both possibilities.
    let o = tempera(&["render", "no-such-scene", "-o", out.to_str().unwrap()]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("no-such-scene") && e.contains("paper-small-light"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A scene file of `triangles` triangle shapes in the Cornell box.
fn scene_of_triangle_shapes(triangles: usize) -> String {
    let (_, cornell) = tempera::scene::load::BUILTIN_SCENES
        .iter()
        .find(|(name, _)| *name == "cornell")
        .unwrap();
    let mut text = cornell.to_string();
    for i in 0..triangles {
        let (x, y) = (
            (i % 100) as f32 * 0.018 - 0.9,
            (i / 100 % 100) as f32 * 0.018 + 0.1,
        );
        text.push_str(&format!(
            "[[shape]]\ntype = \"triangle\"\nmaterial = \"white\"\n\
             vertices = [[{x:.4}, {y:.4}, -0.5000], [{:.4}, {y:.4}, -0.5000], [{x:.4}, {:.4}, -0.5000]]\n",
            x + 0.01,
            y + 0.01
        ));
    }
    text
}

/// Parsing a scene keeps the TOML document tree, about 40 bytes of memory
/// per byte of text (15 MB of triangle shapes was killed at 821 MB under a
/// 16 MiB limit): a file over the 1 MiB limit is refused unread, the message
/// saying that big meshes belong in OBJ files; one under it renders.
#[test]
fn big_scene_files_are_refused_pointing_to_obj_files() {
    let dir = scratch("big-scene");
    let out = dir.join("x.exr");
    let render = |scene: &std::path::Path| {
        tempera(&[
            "render",
            scene.to_str().unwrap(),
            "--method",
            "pt",
            "--spp",
            "1",
            "--resolution",
            "4x4",
            "-o",
            out.to_str().unwrap(),
        ])
    };
    let big = dir.join("big.toml");
    let text = scene_of_triangle_shapes(9000);
    assert!(
        text.len() > 1 << 20 && text.len() < 2 << 20,
        "{}",
        text.len()
    );
    std::fs::write(&big, text).unwrap();
    let o = render(&big);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("larger than the 1 MiB limit") && e.contains("OBJ files"),
        "{e}"
    );
    assert!(!out.exists());

    let small = dir.join("small.toml");
    let text = scene_of_triangle_shapes(6000);
    assert!(text.len() < 1 << 20, "{}", text.len());
    std::fs::write(&small, text).unwrap();
    let o = render(&small);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.exists());
    std::fs::remove_dir_all(&dir).ok();
}

/// The path tracer warned of nothing when no path can reach the light (a
/// black image, exit 0) while the Metropolis methods refuse such a scene:
/// now it says so on stderr, in the Metropolis methods' terms, and still
/// writes its (correctly black) image.
#[test]
fn a_scene_without_light_carrying_paths_is_reported_by_every_method() {
    let dir = scratch("no-light");
    let (_, cornell) = tempera::scene::load::BUILTIN_SCENES
        .iter()
        .find(|(name, _)| *name == "cornell")
        .unwrap();
    let lit = "corner = [-0.24, 1.98, -0.22]\nedge_u = [0.47, 0.0, 0.0]\nedge_v = [0.0, 0.0, 0.38]";
    assert!(cornell.contains(lit));
    // Above the ceiling, facing up, into nothing.
    let away =
        "corner = [-0.24, 2.98, -0.22]\nedge_u = [0.0, 0.0, 0.38]\nedge_v = [0.47, 0.0, 0.0]";
    let scene = dir.join("dark.toml");
    std::fs::write(&scene, cornell.replace(lit, away)).unwrap();
    let out = dir.join("x.exr");
    let run = |scene: &str, method: &str, budget: &[&str]| {
        let mut args = vec!["render", scene, "--method", method];
        args.extend(budget);
        args.extend(["--resolution", "16x16", "-o", out.to_str().unwrap()]);
        tempera(&args)
    };
    let o = run(scene.to_str().unwrap(), "pt", &["--spp", "4"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("warning: the path tracer found no light-carrying path in 1024 camera paths")
            && e.contains("the image is black"),
        "{e}"
    );
    let image = tempera::image_io::read_image(&out).unwrap();
    assert!(image.pixels.iter().all(|p| p.iter().all(|&c| c == 0.0)));
    for method in ["mlt", "remlt", "pssmlt"] {
        let budget = ["--mutations-per-pixel", "4", "--bootstrap", "20000"];
        let o = run(scene.to_str().unwrap(), method, &budget);
        assert_eq!(o.status.code(), Some(1), "{method}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains("found no light-carrying path in"),
            "{method}: {e}"
        );
    }
    // So does `reference`, which path traces too.
    let o = tempera(&[
        "reference",
        scene.to_str().unwrap(),
        "--resolution",
        "8x8",
        "--time",
        "0.2",
        "-o",
        dir.join("ref.exr").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("warning: the path tracer found no light-carrying path in")
            && e.contains("the reference is black"),
        "{e}"
    );
    // A lit scene gets no such warning.
    let o = run("cornell", "pt", &["--spp", "4"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("light-carrying"), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).ok();
}

/// `tempera scaling` prints its table on stdout (one row per size, each
/// measured by a child process, and the throughput on the largest) and its
/// progress on stderr, and keeps the meshes only in a `--dir` it was given.
#[test]
fn scaling_prints_a_row_per_mesh_size() {
    let dir = scratch("scaling");
    let o = tempera(&[
        "scaling",
        "--triangles",
        "2000,6000",
        "--seconds",
        "0.3",
        "--threads",
        "1",
        "--dir",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = table.lines().collect();
    assert_eq!(lines.len(), 5, "{table}");
    assert!(lines[1].contains("load+build s") && lines[1].contains("peak MB"));
    for (line, triangles) in lines[2..4].iter().zip([2028 + 12, 5808 + 12]) {
        let cells: Vec<f64> = line
            .split_whitespace()
            .map(|c| c.parse().unwrap())
            .collect();
        assert_eq!(cells.len(), 6, "{line}");
        assert_eq!(cells[0], triangles as f64, "{line}");
        assert!((cells[4] - cells[2] - cells[3]).abs() < 2e-3, "{line}");
        assert!(cells[5] > 1.0, "peak memory in MB: {line}");
    }
    assert!(
        lines[4].starts_with("path tracing the 5820-triangle scene")
            && lines[4].contains("1 thread"),
        "{table}"
    );
    assert!(stderr(&o).contains("generating a mesh of about 6000 triangles"));
    assert!(dir.join("mesh-5808.obj").exists() && dir.join("scene-5808.toml").exists());
    std::fs::remove_dir_all(&dir).ok();
}

/// Scene warnings are printed once as `FILE:LINE:COL: warning: …` (they
/// were printed as "warning: FILE:LINE:COL: warning: …"), OBJ warnings with
/// the column of their `f` statement too (they had none).
#[test]
fn scene_warnings_are_located_and_said_once() {
    let dir = scratch("located");
    let (_, cornell) = tempera::scene::load::BUILTIN_SCENES
        .iter()
        .find(|(name, _)| *name == "cornell")
        .unwrap();
    std::fs::write(
        dir.join("m.obj"),
        "v 0 0 0\nv 0.5 0 0\nv 0 0.5 0\nv 1 0 0\nf 1 2 3\n  f 1 2 4\n",
    )
    .unwrap();
    let scene = dir.join("w.toml");
    let text = format!(
        "{cornell}\n[materials.unused]\ndiffuse = [0.5, 0.5, 0.5]\n\n\
         [[shape]]\ntype = \"mesh\"\nmaterial = \"white\"\nfile = \"m.obj\"\n"
    );
    std::fs::write(&scene, text).unwrap();
    let out = dir.join("x.exr");
    let o = tempera(&[
        "render",
        scene.to_str().unwrap(),
        "--method",
        "pt",
        "--spp",
        "1",
        "--resolution",
        "4x4",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    let warnings: Vec<&str> = e.lines().filter(|l| l.contains("warning")).collect();
    assert_eq!(warnings.len(), 2, "{e}");
    for w in &warnings {
        assert_eq!(w.matches("warning").count(), 1, "{w}");
        let (location, _) = w.split_once(": warning: ").expect(w);
        let mut parts = location.rsplitn(3, ':');
        let column: usize = parts.next().unwrap().parse().expect(w);
        let line: usize = parts.next().unwrap().parse().expect(w);
        assert!(line > 0 && column > 0, "{w}");
    }
    let obj = format!("{}:6:3: warning: degenerate", dir.join("m.obj").display());
    assert!(warnings.iter().any(|w| w.starts_with(&obj)), "{e}");
    assert!(
        warnings
            .iter()
            .any(|w| w.starts_with(&format!("{}:", scene.display())) && w.contains("unused")),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Option lines of a `--help` text that have no description, on their
/// line or indented on the next.
fn options_without_help(help: &str) -> Vec<String> {
    let lines: Vec<&str> = help.lines().collect();
    let indent = |l: &str| l.len() - l.trim_start().len();
    let mut missing = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let t = line.trim_start();
        let is_option = t.starts_with("--")
            || (t.starts_with('-') && t[1..].starts_with(|c: char| c.is_ascii_alphabetic()));
        if !is_option || indent(line) == 0 {
            continue;
        }
        // A default alone (`[default: 16]`) is no description.
        let same_line = t.split_once("  ").is_some_and(|(_, rest)| {
            let rest = rest.trim();
            !rest.is_empty() && !rest.starts_with('[')
        });
        let next_line = lines.get(i + 1).is_some_and(|n| {
            let nt = n.trim_start();
            !nt.is_empty() && !nt.starts_with('-') && indent(n) > indent(line)
        });
        if !same_line && !next_line {
            missing.push(t.to_string());
        }
    }
    missing
}

/// Every option of every command has help text (`reference` and
/// `convergence` had five without), and the README's synopsis names every
/// one of them.
#[test]
fn every_option_has_help_and_is_in_the_readme() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md")).unwrap();
    let start = readme.find("## Command line").unwrap();
    let synopsis = &readme[start..];
    let synopsis = &synopsis[..synopsis.find("```\n\n").unwrap()];
    for command in [
        "render",
        "compare",
        "bench",
        "reference",
        "convergence",
        "scaling",
    ] {
        let o = tempera(&[command, "--help"]);
        assert!(o.status.success());
        let help = String::from_utf8_lossy(&o.stdout);
        assert_eq!(
            options_without_help(&help),
            Vec::<String>::new(),
            "{command}:\n{help}"
        );
        let line = synopsis
            .lines()
            .skip_while(|l| !l.starts_with(&format!("tempera {command}")))
            .take_while(|l| l.starts_with(&format!("tempera {command}")) || l.starts_with(' '))
            .collect::<Vec<_>>()
            .join("\n");
        // Each option as the forms the synopsis may use (`-o` or `--output`).
        let options = help.lines().filter_map(|l| {
            let t = l.trim_start();
            let indent = l.len() - t.len();
            if !(1..=6).contains(&indent) || !t.starts_with('-') {
                return None;
            }
            let forms: Vec<String> = t
                .split_whitespace()
                .take_while(|w| w.starts_with('-'))
                .map(|w| w.trim_end_matches(',').to_string())
                .collect();
            Some(forms)
        });
        for forms in options {
            if forms.iter().any(|f| f == "--help") {
                continue;
            }
            let flag = forms.join(" / ");
            assert!(
                forms
                    .iter()
                    .any(|f| line.contains(&format!("{f} ")) || line.contains(&format!("{f}]"))),
                "README synopsis of `tempera {command}` lacks {flag}:\n{line}"
            );
        }
    }
}

/// The Metropolis methods' cap of 16 segments is in `--help` and refused
/// as a usage error before the scene is loaded and the render announced
/// (the "rendering…" line came first); the path tracer takes more.
#[test]
fn the_metropolis_path_length_cap_is_documented_and_checked_first() {
    let o = tempera(&["render", "--help"]);
    let help = String::from_utf8_lossy(&o.stdout);
    assert!(
        help.contains("up to 16 for the Metropolis methods"),
        "{help}"
    );
    let dir = scratch("max-length");
    let out = dir.join("x.exr");
    for method in ["remlt", "mlt", "pssmlt"] {
        let o = tempera(&[
            "render",
            "--method",
            method,
            "--max-length",
            "17",
            "-o",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{method}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains("--max-length 17") && e.contains("16 segments"),
            "{e}"
        );
        assert!(!e.contains("rendering"), "{method}: {e}");
    }
    let o = tempera(&[
        "render",
        "--method",
        "pt",
        "--spp",
        "1",
        "--resolution",
        "4x4",
        "--max-length",
        "17",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).ok();
}
