//! The output-folder rules of the run commands, on real folders: a run never deletes a file it
//! did not write (least of all its inputs), `--force` replaces only an earlier run of the same
//! command, `--resume` refuses changed inputs or configuration, and an interrupted run leaves
//! whole files or none.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use elastica::mesh::generators::{Axis, bend, icosphere};
use elastica::mesh::{Mesh, read_mesh, write_mesh};

use crate::common::{elastica, run_error, run_json};

/// Two frames of 3 rendered-off stages, small enough to run in a second.
const QUICK: &str = "[geodesic]\nframes = [3, 5]\n[geodesic.solver]\nmax_iterations = 40\n\
                     [output]\nrender = false\n";

struct Folder {
    dir: tempfile::TempDir,
}

impl Folder {
    fn new() -> Self {
        let folder = Folder {
            dir: tempfile::tempdir().expect("temp dir"),
        };
        std::fs::write(folder.path("quick.toml"), QUICK).unwrap();
        folder
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    fn s(&self, name: &str) -> String {
        self.path(name).display().to_string()
    }

    /// A sphere and two bent copies, one connectivity.
    fn meshes(&self) -> [String; 3] {
        let a = icosphere(2, 1.0);
        for (name, mesh) in [
            ("a.ply", a.clone()),
            ("b.ply", bend(&a, Axis::X, 0.6)),
            ("c.ply", bend(&a, Axis::Y, 0.4)),
        ] {
            write_mesh(self.path(name), &mesh).unwrap();
        }
        [self.s("a.ply"), self.s("b.ply"), self.s("c.ply")]
    }

    /// A finer sphere `a.ply`, a bent copy `b.ply` and `long.toml`: three stages that checkpoint
    /// every iteration and take seconds; returns the sphere.
    fn long_run(&self) -> Mesh {
        let a = icosphere(3, 1.0);
        write_mesh(self.path("a.ply"), &a).unwrap();
        write_mesh(self.path("b.ply"), &bend(&a, Axis::X, 0.8)).unwrap();
        std::fs::write(
            self.path("long.toml"),
            "[geodesic]\nframes = [3, 6, 12]\n[output]\nrender = false\ncheckpoint_every = 1\n",
        )
        .unwrap();
        a
    }

    /// `geodesic a b --out out` (quiet, quick) with `extra` flags.
    fn geodesic(&self, a: &str, b: &str, out: &str, extra: &[&str]) -> Vec<String> {
        let mut args: Vec<String> = ["geodesic", a, b, "--out", out, "--config"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        args.push(self.s("quick.toml"));
        args.extend(["--quiet", "--json"].map(String::from));
        args.extend(extra.iter().map(|s| s.to_string()));
        args
    }
}

fn strs(args: &[String]) -> Vec<&str> {
    args.iter().map(String::as_str).collect()
}

fn names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// The repro: frames of a sequence, and `--out` the sequence's own folder.
#[test]
fn a_folder_of_inputs_is_refused_and_left_as_it_was() {
    let f = Folder::new();
    let seq = f.path("seq");
    std::fs::create_dir(&seq).unwrap();
    let a = icosphere(2, 1.0);
    for s in 0..3 {
        write_mesh(
            seq.join(format!("frame_{s:03}.ply")),
            &bend(&a, Axis::X, 0.2 * s as f64),
        )
        .unwrap();
    }
    let before = names(&seq);
    let (first, last) = (f.s("seq/frame_000.ply"), f.s("seq/frame_002.ply"));
    let seq_s = seq.display().to_string();
    for extra in [&[][..], &["--force"][..]] {
        let message = run_error(&strs(&f.geodesic(&first, &last, &seq_s, extra)));
        assert!(message.contains("holds no elastica run"), "{message}");
        assert_eq!(names(&seq), before, "nothing was written or deleted");
    }
    assert_eq!(
        read_mesh(seq.join("frame_001.ply")).unwrap(),
        bend(&a, Axis::X, 0.2)
    );
}

#[test]
fn force_replaces_only_what_the_earlier_run_wrote() {
    let f = Folder::new();
    let [a, b, c] = f.meshes();
    let out = f.s("run");
    run_json(&strs(&f.geodesic(&a, &b, &out, &[])));
    let marker: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(f.path("run/run.json")).unwrap()).unwrap();
    assert_eq!(marker["command"], "geodesic");
    assert_eq!(marker["inputs"].as_array().unwrap().len(), 2);
    assert!(f.path("run/frame_004.ply").exists());

    // a second run without --force is refused and names the way out
    let message = run_error(&strs(&f.geodesic(&a, &c, &out, &[])));
    assert!(
        message.contains("--force") && message.contains("--resume"),
        "{message}"
    );
    // another command does not take the folder, even with --force
    let message = run_error(&[
        "match",
        &a,
        &c,
        "--out",
        &out,
        "--force",
        "--quiet",
        "--config",
        &f.s("quick.toml"),
    ]);
    assert!(message.contains("not of `match`"), "{message}");

    // with --force: the user's own file stays, the earlier frames go, the new ones are written
    std::fs::write(f.path("run/notes.txt"), "mine").unwrap();
    std::fs::write(
        f.path("three.toml"),
        QUICK.replace("frames = [3, 5]", "frames = [3]"),
    )
    .unwrap();
    let mut args = f.geodesic(&a, &c, &out, &["--force"]);
    let config = args.iter().position(|s| s.ends_with("quick.toml")).unwrap();
    args[config] = f.s("three.toml");
    run_json(&strs(&args));
    assert_eq!(
        std::fs::read_to_string(f.path("run/notes.txt")).unwrap(),
        "mine"
    );
    assert!(f.path("run/frame_002.ply").exists());
    assert!(
        !f.path("run/frame_003.ply").exists(),
        "the earlier run's extra frames are gone"
    );
    assert_eq!(
        read_mesh(f.path("run/frame_002.ply")).unwrap(),
        read_mesh(&c).unwrap()
    );
}

#[test]
fn resume_refuses_other_inputs_and_an_edited_configuration() {
    let f = Folder::new();
    let [a, b, c] = f.meshes();
    let out = f.s("run");
    run_json(&strs(&f.geodesic(&a, &b, &out, &[])));
    let resume = |end: &str| run_error(&["geodesic", &a, end, "--resume", &out, "--quiet"]);
    let message = resume(&c);
    assert!(
        message.contains("input 2 differs")
            && message.contains("b.ply")
            && message.contains("c.ply"),
        "{message}"
    );
    // the same file name with other content is caught by its hash
    std::fs::copy(&c, &b).unwrap();
    let message = resume(&b);
    assert!(message.contains("input 2 differs"), "{message}");

    let f = Folder::new();
    let [a, b, _] = f.meshes();
    let out = f.s("run");
    run_json(&strs(&f.geodesic(&a, &b, &out, &[])));
    let config = f.path("run/config.toml");
    let text = std::fs::read_to_string(&config).unwrap();
    std::fs::write(
        &config,
        text.replace("max_iterations = 40", "max_iterations = 41"),
    )
    .unwrap();
    let message = run_error(&["geodesic", &a, &b, "--resume", &out, "--quiet"]);
    assert!(message.contains("config.toml changed"), "{message}");
}

/// Killed at different moments, a run leaves either no `report.json`, or a complete run: every
/// frame file it holds reads back whole.
#[test]
fn a_killed_run_leaves_whole_files_or_none() {
    let f = Folder::new();
    let a = f.long_run();
    for (k, millis) in [150u64, 400, 900, 1600].into_iter().enumerate() {
        let out = f.path(&format!("run{k}"));
        let mut child = Command::new(env!("CARGO_BIN_EXE_elastica"))
            .args([
                "geodesic",
                &f.s("a.ply"),
                &f.s("b.ply"),
                "--quiet",
                "--config",
            ])
            .arg(f.path("long.toml"))
            .arg("--out")
            .arg(&out)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("the binary starts");
        std::thread::sleep(Duration::from_millis(millis));
        let _ = child.kill();
        child.wait().unwrap();
        if !out.exists() {
            continue;
        }
        for name in names(&out) {
            if name.starts_with("frame_") {
                let mesh = read_mesh(out.join(&name))
                    .unwrap_or_else(|e| panic!("killed after {millis} ms: {name} is torn: {e}"));
                assert_eq!(mesh.n_vertices(), a.n_vertices());
            }
            assert!(
                !name.ends_with(".json") || {
                    let text = std::fs::read_to_string(out.join(&name)).unwrap();
                    serde_json::from_str::<serde_json::Value>(&text).is_ok()
                },
                "killed after {millis} ms: {name} is torn"
            );
        }
        if out.join("report.json").exists() {
            let report: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap())
                    .unwrap();
            for file in report["files"].as_array().unwrap() {
                assert!(
                    out.join(file.as_str().unwrap()).exists(),
                    "{file} is listed"
                );
            }
        } else {
            // an interrupted run resumes
            run_json(&[
                "geodesic",
                &f.s("a.ply"),
                &f.s("b.ply"),
                "--resume",
                &out.display().to_string(),
                "--quiet",
                "--json",
            ]);
            assert!(out.join("report.json").exists());
        }
    }
}

/// Item 6 of the issue: a configuration whose run cannot fit in memory is refused before the
/// run folder is created, with the estimate and the way out; the panel sizes count too.
#[test]
fn a_run_above_the_memory_ceiling_is_refused_before_it_writes() {
    let f = Folder::new();
    let [a, b, _] = f.meshes();
    std::fs::write(
        f.path("huge.toml"),
        "[geodesic]\nframes = [3, 100000000000]\n",
    )
    .unwrap();
    let out = f.s("huge");
    let message = run_error(&[
        "geodesic",
        &a,
        &b,
        "--out",
        &out,
        "--config",
        &f.s("huge.toml"),
        "--quiet",
    ]);
    for part in [
        "100000000000 frames of 320 faces",
        "the available memory",
        "--memory-limit",
    ] {
        assert!(message.contains(part), "{part:?} in {message}");
    }
    assert!(!f.path("huge").exists(), "nothing was written");

    // pictures: 11 panels of 16384 x 16384 pixels are 47 GB
    std::fs::write(
        f.path("panels.toml"),
        "[output]\npanel_width = 16384\npanel_height = 16384\n",
    )
    .unwrap();
    let message = run_error(&[
        "geodesic",
        &a,
        &b,
        "--out",
        &out,
        "--config",
        &f.s("panels.toml"),
        "--memory-limit",
        "24",
    ]);
    assert!(
        message.contains("11 panels of 16384x16384 pixels"),
        "{message}"
    );
    assert!(message.contains("24.000 GB (--memory-limit)"), "{message}");

    // an explicit limit below a small run's estimate refuses it; a large one lets it run
    let tiny = run_error(&strs(&f.geodesic(
        &a,
        &b,
        &out,
        &["--memory-limit", "0.01"],
    )));
    assert!(tiny.contains("5 frames of 320 faces"), "{tiny}");
    run_json(&strs(&f.geodesic(&a, &b, &out, &["--memory-limit", "4"])));
    // (clap's usage error spans several lines)
    let bad = elastica(&strs(&f.geodesic(&a, &b, &out, &["--memory-limit", "-1"])));
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert!(!bad.status.success());
    assert!(
        stderr.contains("not a positive number of gigabytes"),
        "{stderr}"
    );
}

/// Item 7 of the issue: without a terminal every stage prints its start, progress and end to
/// stderr; the first SIGINT stops the running stage, keeps its checkpoint and prints the exact
/// command that resumes the run, which then completes.
#[test]
fn sigint_keeps_the_checkpoint_and_prints_the_resume_command() {
    let f = Folder::new();
    f.long_run();
    let out = f.path("run");
    let child = Command::new(env!("CARGO_BIN_EXE_elastica"))
        .args([
            "geodesic",
            &f.s("a.ply"),
            &f.s("b.ply"),
            "--json",
            "--config",
        ])
        .arg(f.path("long.toml"))
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary starts");
    let checkpoint = out.join("checkpoint.json");
    for _ in 0..400 {
        if checkpoint.exists() {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(checkpoint.exists(), "the first stage checkpoints");
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "{stderr}");
    assert!(
        stderr.contains("stage 1/3 geodesic 3 frames: started (at most 2000 iterations)"),
        "{stderr}"
    );
    assert!(stderr.contains("interrupted in \"geodesic"), "{stderr}");
    assert!(stderr.contains("the iterate is saved in"), "{stderr}");
    let hint = stderr
        .lines()
        .find_map(|l| l.strip_prefix("elastica: resume with: "))
        .unwrap_or_else(|| panic!("no resume command in {stderr}"));
    let words: Vec<&str> = hint.split_whitespace().collect();
    assert!(
        hint.contains(&format!("--resume {}", out.display())) && !hint.contains("--out"),
        "{hint}"
    );
    assert!(
        !hint.contains("--config"),
        "the run folder holds the configuration: {hint}"
    );
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&checkpoint).unwrap()).unwrap();
    assert!(saved["x"].as_array().is_some_and(|x| !x.is_empty()));

    let resumed = run_json(&words[1..]);
    assert_eq!(resumed["totals"]["stages"], 3, "{resumed}");
    let (long, fresh_out) = (f.s("long.toml"), f.s("fresh"));
    let fresh = run_json(&[
        "geodesic",
        &f.s("a.ply"),
        &f.s("b.ply"),
        "--out",
        &fresh_out,
        "--config",
        &long,
        "--quiet",
        "--json",
    ]);
    let (e1, e2) = (
        resumed["totals"]["energy"].as_f64().unwrap(),
        fresh["totals"]["energy"].as_f64().unwrap(),
    );
    assert!(
        (e1 - e2).abs() <= 1e-3 * e2,
        "resumed {e1}, uninterrupted {e2}"
    );
}
