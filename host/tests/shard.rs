//! Sharded renders through the `tempera` program: shards merged are the
//! single run to the byte for every method, incompatible or damaged parts
//! are refused by name, an interrupted or killed shard leaves a valid part
//! or none, and reference shards merge into a reference.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};
use tempera::render::part::Part;

fn tempera(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tempera"))
        .args(args)
        .output()
        .expect("run tempera")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tempera-shard-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ok(o: Output, what: &str) -> Output {
    assert!(o.status.success(), "{what} failed:\n{}", stderr(&o));
    o
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The options of a small render of `method` on 4 threads (the lanes the
/// shards split) with a per-pixel budget. `method` may carry the method's
/// own options after its name ("remlt --estimator mixture").
fn render_args(method: &str, seed: &str) -> Vec<String> {
    let mut words = method.split(' ');
    let method = words.next().unwrap();
    let mut a: Vec<String> = [
        "render",
        "paper",
        "--method",
        method,
        "--resolution",
        "20x16",
        "--threads",
        "4",
        "--seed",
        seed,
    ]
    .map(String::from)
    .to_vec();
    a.extend(words.map(String::from));
    if method == "pt" {
        a.extend(["--spp", "6"].map(String::from));
    } else {
        a.extend(
            [
                "--mutations-per-pixel",
                "6",
                "--chains",
                "7",
                "--bootstrap",
                "9000",
            ]
            .map(String::from),
        );
    }
    a
}

fn run(args: &[String], extra: &[&str]) -> Output {
    let mut all: Vec<&str> = args.iter().map(String::as_str).collect();
    all.extend_from_slice(extra);
    tempera(&all)
}

/// Shards `0..n` of `method` into `dir`, returning the parts.
fn shards(dir: &Path, method: &str, seed: &str, n: u32) -> Vec<PathBuf> {
    (0..n)
        .map(|i| {
            let part = dir.join(format!(
                "{}-{seed}-{i}-of-{n}.part",
                method.replace(' ', "")
            ));
            ok(
                run(
                    &render_args(method, seed),
                    &["--shard", &format!("{i}/{n}"), "-o", s(&part)],
                ),
                &format!("shard {i}/{n} of {method}"),
            );
            part
        })
        .collect()
}

fn merge(out: &Path, parts: &[PathBuf], extra: &[&str]) -> Output {
    let mut args = vec!["merge", "-o", s(out)];
    args.extend_from_slice(extra);
    args.extend(parts.iter().map(|p| s(p)));
    tempera(&args)
}

#[test]
fn shards_merged_are_the_single_run_to_the_byte_for_every_method() {
    let dir = scratch("exact");
    for method in [
        "pt",
        "mlt",
        "pssmlt",
        "remlt",
        "remlt --space path --estimator mixture --perturbation per-vertex --swaps even-odd --light-tracing 0.5",
        "mlt --light-tracing 0.5",
        "remlt --space primary --estimator mixture --level0-moves 5 --path-moves 0.3",
        // Every shard runs the same warm-up, so chooses the same ladder.
        "remlt --levels feedback",
        // The films' second accumulator (independent samples) travels in
        // the parts too.
        "pssmlt --estimator combined",
        "mlt --space path --estimator combined",
        "remlt --estimator combined --path-moves 0.3",
        "remlt --estimator mixture-combined --level0-moves 4",
        "remlt --space path --reconnection 0.5",
        "mlt --space path --reconnection 0.3 --caustic 0.4",
    ] {
        let single = dir.join(format!("{}-single.exr", method.replace(' ', "")));
        ok(
            run(&render_args(method, "7"), &["-o", s(&single)]),
            "the single run",
        );
        let image = tempera::image::io::read_image(&single).unwrap();
        assert!(
            image.channel_means()[0] > 0.0,
            "{method}: the single run is black, so equality would prove nothing"
        );
        // 3 shards of 4 lanes (blocks of 1, 1 and 2 lanes) and 4 of 4,
        // given to the merge in another order than their indices.
        for n in [3, 4] {
            let mut parts = shards(&dir, method, "7", n);
            parts.reverse();
            let merged = dir.join(format!("{}-merged-{n}.exr", method.replace(' ', "")));
            ok(merge(&merged, &parts, &[]), "the merge");
            assert!(
                std::fs::read(&single).unwrap() == std::fs::read(&merged).unwrap(),
                "{method}: {n} shards merged differ from the single run"
            );
        }
    }
    // The equality is not that of any two renders: another seed's differs.
    let other = dir.join("other-seed.exr");
    ok(
        run(&render_args("remlt", "8"), &["-o", s(&other)]),
        "seed 8",
    );
    assert!(std::fs::read(dir.join("remlt-single.exr")).unwrap() != std::fs::read(&other).unwrap());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn parts_of_other_renders_duplicates_and_missing_shards_are_refused_by_name() {
    let dir = scratch("refuse");
    let parts = shards(&dir, "mlt", "7", 3);
    let out = dir.join("out.exr");
    let other_seed = shards(&dir, "mlt", "8", 3);
    let other_method = shards(&dir, "pssmlt", "7", 3);
    let other_light_tracing = shards(&dir, "mlt --light-tracing 0.5", "7", 3);
    let other_pool = shards(&dir, "mlt --bootstrap-samples discard", "7", 3);
    let other_weight = shards(&dir, "mlt --chain-weight 1", "7", 3);
    let split_in_two = shards(&dir, "mlt", "7", 2);
    let other_scene = dir.join("cornell.part");
    let mut cornell = render_args("mlt", "7");
    cornell[1] = "cornell".into();
    ok(
        run(&cornell, &["--shard", "1/3", "-o", s(&other_scene)]),
        "cornell shard",
    );
    let p = |v: &[&PathBuf]| v.iter().map(|p| (*p).clone()).collect::<Vec<_>>();
    let cases: Vec<(Vec<PathBuf>, &str)> = vec![
        (p(&[&parts[0], &other_seed[1], &parts[2]]), "option seed 7"),
        (
            p(&[&parts[0], &other_method[1], &parts[2]]),
            "option method mlt",
        ),
        (
            p(&[&parts[0], &other_light_tracing[1], &parts[2]]),
            "option light-tracing 0",
        ),
        (
            p(&[&parts[0], &other_pool[1], &parts[2]]),
            "option bootstrap-samples (none)",
        ),
        (
            p(&[&parts[0], &other_weight[1], &parts[2]]),
            "option chain-weight 0.1",
        ),
        (
            p(&[&parts[0], &other_scene, &parts[2]]),
            "scene (content hash)",
        ),
        (
            p(&[&parts[0], &split_in_two[1], &parts[2]]),
            "shards split differently",
        ),
        (
            p(&[&parts[0], &parts[1], &parts[1], &parts[2]]),
            "shard 1/3 is given twice",
        ),
        (p(&[&parts[0], &parts[2]]), "missing shard 1 of 3"),
        (p(&[&parts[2]]), "missing shards 0, 1 of 3"),
    ];
    for (given, message) in cases {
        let o = merge(&out, &given, &[]);
        assert_eq!(o.status.code(), Some(1), "{given:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(message), "{message}: {}", stderr(&o));
        assert!(!out.exists(), "{message}: an image was written");
    }
    // Asked to, the merge goes on without the missing shard and says so,
    // on the terminal and in the image's header.
    let o = ok(
        merge(
            &out,
            &[parts[0].clone(), parts[2].clone()],
            &["--allow-missing"],
        ),
        "--allow-missing",
    );
    assert!(
        stderr(&o).contains("without shard 1 of 3"),
        "{}",
        stderr(&o)
    );
    let attributes = tempera::image::io::read_exr_attributes(&out).unwrap();
    assert!(
        attributes.contains(&("tempera:missing-shards".into(), "1 of 3".into())),
        "{attributes:?}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn damaged_truncated_and_foreign_files_are_refused_without_a_panic() {
    let dir = scratch("damaged");
    let parts = shards(&dir, "pt", "7", 2);
    let bytes = std::fs::read(&parts[1]).unwrap();
    let out = dir.join("out.exr");
    let damaged = dir.join("damaged.part");
    let mut flipped = bytes.clone();
    let middle = flipped.len() / 2;
    flipped[middle] ^= 1;
    let cases: Vec<(Vec<u8>, &str)> = vec![
        (bytes[..bytes.len() / 3].to_vec(), "truncated"),
        (bytes[..bytes.len() - 1].to_vec(), "damaged"),
        (flipped, "checksum does not match"),
        (b"P6 not a part".to_vec(), "not a tempera part file"),
        (Vec::new(), "not a tempera part file"),
    ];
    for (content, message) in cases {
        std::fs::write(&damaged, &content).unwrap();
        let o = merge(&out, &[parts[0].clone(), damaged.clone()], &[]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{message}: {err}");
        assert!(
            err.contains("damaged.part") && err.contains(message),
            "{message}: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
    let o = merge(&out, &[dir.join("absent.part")], &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("absent.part"), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_shard_arguments_are_usage_errors() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["render", "--threads", "2", "--shard", "3/2"],
            "numbered 0 to 1",
        ),
        (
            &["render", "--threads", "2", "--shard", "0/0"],
            "shard count",
        ),
        (
            &["render", "--threads", "2", "--shard", "2"],
            "is not a shard I/N",
        ),
        (
            &["render", "--threads", "2", "--shard", "a/2"],
            "not a whole number",
        ),
        (
            &["render", "--shard", "0/2", "-o", "x.part"],
            "needs --threads",
        ),
        (
            &["render", "--threads", "2", "--shard", "0/4", "-o", "x.part"],
            "give --threads 4 or more",
        ),
        (
            &[
                "render",
                "--threads",
                "8",
                "--chains",
                "2",
                "--shard",
                "0/4",
                "-o",
                "x.part",
            ],
            "give --chains 4 or more",
        ),
        (
            &["render", "--threads", "4", "--shard", "0/4", "-o", "x.exr"],
            "must end in .part",
        ),
        (
            &[
                "render",
                "--threads",
                "4",
                "--shard",
                "0/4",
                "--png",
                "x.png",
            ],
            "--png does not go with --shard",
        ),
        (
            &["reference", "--shard", "0/1", "-o", "r.exr"],
            "must end in .part",
        ),
        (&["merge", "-o", "x.png", "a.part"], "must end in .exr"),
    ];
    for (args, message) in cases {
        let o = tempera(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(message), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn a_rerun_shard_replaces_its_part_and_leaves_no_temporary_file() {
    let dir = scratch("rerun");
    let part = dir.join("p.part");
    for seed in ["7", "8"] {
        ok(
            run(
                &render_args("pssmlt", seed),
                &["--shard", "1/2", "-o", s(&part)],
            ),
            "shard",
        );
    }
    let header = Part::read(&part).unwrap().header;
    assert_eq!(header.options["seed"], "8");
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["p.part"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Starts a shard too long to finish, sends it `signal` after a second,
/// and returns its exit status.
fn signalled_shard(part: &Path, signal: &str) -> Option<i32> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_tempera"))
        .args([
            "render",
            "--method",
            "mlt",
            "--resolution",
            "32x32",
            "--threads",
            "4",
            "--mutations-per-pixel",
            "1000000",
            "--shard",
            "2/4",
            "-o",
            s(part),
        ])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    let status = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let start = Instant::now();
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s.code();
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "did not stop after SIG{signal}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn a_signalled_shard_leaves_a_valid_part_and_a_killed_one_its_old_part() {
    let dir = scratch("signal");
    let part = dir.join("p.part");
    // SIGTERM (what Slurm and Kubernetes send): the part so far, marked
    // interrupted, exit 130.
    assert_eq!(signalled_shard(&part, "TERM"), Some(130));
    let first = Part::read(&part).expect("a valid part");
    assert!(first.header.interrupted);
    assert_eq!(first.header.shard.index, 2);
    // SIGKILL, which no program can catch: the old part, whole.
    assert_eq!(signalled_shard(&part, "KILL"), None);
    assert_eq!(Part::read(&part).expect("the old part"), first);
    // The merge takes an interrupted part, and says it was.
    let out = dir.join("out.exr");
    let o = ok(merge(&out, &[part], &["--allow-missing"]), "merge");
    assert!(
        stderr(&o).contains("shard 2 was interrupted"),
        "{}",
        stderr(&o)
    );
    let attributes = tempera::image::io::read_exr_attributes(&out).unwrap();
    assert!(
        attributes.contains(&("tempera:interrupted-shards".into(), "2 of 4".into())),
        "{attributes:?}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn reference_shards_merge_into_a_reference_that_extends() {
    let dir = scratch("reference");
    let parts: Vec<PathBuf> = (0..2).map(|i| dir.join(format!("r{i}.part"))).collect();
    let reference = |extra: &[&str]| {
        let mut args = vec![
            "reference",
            "cornell",
            "--resolution",
            "12x12",
            "--time",
            "0.3",
            "--threads",
            "2",
        ];
        args.extend_from_slice(extra);
        tempera(&args)
    };
    for (i, p) in parts.iter().enumerate() {
        ok(
            reference(&["--shard", &format!("{i}/2"), "-o", s(p)]),
            "reference shard",
        );
    }
    // A re-run shard extends its part (references are resumable).
    let passes = |p: &Path| match Part::read(p).unwrap().header.stats {
        tempera::render::part::PartStats::Reference { passes } => passes,
        other => panic!("not a reference part: {other:?}"),
    };
    let before = passes(&parts[0]);
    assert!(before > 0);
    ok(reference(&["--shard", "0/2", "-o", s(&parts[0])]), "again");
    assert!(passes(&parts[0]) > before);
    let exr = dir.join("ref.exr");
    let o = ok(merge(&exr, &parts, &[]), "merge of reference parts");
    assert!(stderr(&o).contains("reference shards"), "{}", stderr(&o));
    let info = tempera::bench::reference::read_info(&exr).unwrap();
    let samples = |p: &Path| match Part::read(p).unwrap().data {
        tempera::render::part::PartData::Reference(film) => film.total_samples(),
        other => panic!("not a reference part: {other:?}"),
    };
    let total = samples(&parts[0]) + samples(&parts[1]);
    assert!(total > 0);
    assert_eq!(info.mean_samples_per_pixel, total as f64 / 144.0);
    // Shard i used streams i + 2p, p < its passes: a single machine
    // extending the merged reference starts beyond them all.
    let last_stream = (0..2).map(|i| i + 2 * passes(&parts[i as usize]) - 1).max();
    assert!(info.next_pass > last_stream.unwrap(), "{info:?}");
    // The merged reference is one like any other: it extends on one machine.
    ok(reference(&["-o", s(&exr)]), "extend the merged reference");
    let extended = tempera::bench::reference::read_info(&exr).unwrap();
    assert!(extended.mean_samples_per_pixel > info.mean_samples_per_pixel);
    // A render's part is not a reference shard's.
    let render_part = dir.join("render.part");
    ok(
        run(
            &render_args("pt", "1"),
            &["--shard", "0/2", "-o", s(&render_part)],
        ),
        "render shard",
    );
    let o = reference(&["--shard", "0/2", "-o", s(&render_part)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("refusing to extend it"),
        "{}",
        stderr(&o)
    );
    let o = merge(&exr, &[parts[0].clone(), render_part], &[]);
    assert!(stderr(&o).contains("kind:"), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn convergence_prints_or_runs_its_reference_shards() {
    let dir = scratch("convergence");
    let refs = dir.join("refs");
    let out = dir.join("out");
    let common = [
        "convergence",
        "--quick",
        "--scenes",
        "cornell",
        "--methods",
        "pt",
        "--shards",
        "2",
        "--references",
        s(&refs),
        "--out",
        s(&out),
    ];
    let o = ok(tempera(&common), "convergence --shards");
    let commands = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<&str> = commands.lines().collect();
    assert_eq!(lines.len(), 4, "{commands}");
    assert!(lines[0].starts_with("mkdir -p "), "{commands}");
    assert!(lines[1].contains("--shard 0/2") && lines[2].contains("--shard 1/2"));
    assert!(lines[3].starts_with("tempera merge -o "), "{commands}");
    // Printing runs nothing.
    assert!(!refs.join("quick").join("cornell-24x24.exr").exists());
    // The printed commands, run by a shell, build the reference ...
    let status = Command::new("sh")
        .args(["-e", "-c", &commands])
        .env(
            "PATH",
            format!(
                "{}:{}",
                Path::new(env!("CARGO_BIN_EXE_tempera"))
                    .parent()
                    .unwrap()
                    .display(),
                std::env::var("PATH").unwrap()
            ),
        )
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    let info = tempera::bench::reference::read_info(&refs.join("quick").join("cornell-24x24.exr"))
        .expect("the merged reference");
    assert!(info.min_samples_per_pixel > 0);
    // ... after which there is nothing left to print.
    let o = ok(tempera(&common), "convergence --shards again");
    assert!(o.stdout.is_empty());
    // --run-shards builds them here, then runs the benchmark.
    std::fs::remove_dir_all(&refs).unwrap();
    let mut run = common.to_vec();
    run.push("--run-shards");
    ok(tempera(&run), "convergence --run-shards");
    assert!(refs.join("quick").join("cornell-24x24.exr").exists());
    assert!(out.join("runs.csv").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The default pool grows until b is known to 1%: every shard must stop it
/// at the same size, drawing it on its own (fewer) threads.
#[test]
fn shards_of_a_render_with_the_adaptive_bootstrap_are_the_single_run() {
    let dir = scratch("adaptive");
    let args: Vec<String> = [
        "render",
        "cornell-sphere",
        "--method",
        "remlt",
        "--resolution",
        "24x16",
        "--threads",
        "4",
        "--mutations-per-pixel",
        "4",
    ]
    .map(String::from)
    .to_vec();
    let single = dir.join("single.exr");
    ok(run(&args, &["-o", s(&single)]), "the single run");
    let parts: Vec<PathBuf> = (0..2)
        .map(|i| {
            let part = dir.join(format!("{i}.part"));
            ok(
                run(&args, &["--shard", &format!("{i}/2"), "-o", s(&part)]),
                "shard",
            );
            part
        })
        .collect();
    let merged = dir.join("merged.exr");
    ok(merge(&merged, &parts, &[]), "the merge");
    assert!(std::fs::read(&single).unwrap() == std::fs::read(&merged).unwrap());
    std::fs::remove_dir_all(&dir).unwrap();
}
