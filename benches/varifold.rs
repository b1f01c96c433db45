//! Varifold distance throughput, Gaussian × unoriented kernel, in face pairs per second.
//!
//! One evaluation visits `|S|·(|S| + |T|)` face pairs (the source's self term and the cross term;
//! the target's self term is cached in `VarifoldTarget`). Criterion runs on a one-thread pool
//! unless a name says otherwise, so its elements/s are pairs per second per core (by wall time).
//!
//! Groups (see `benches/README.md` for the commands and the latest figures):
//!
//! * `precision`: value and value + gradient, f64 and f32 pair arithmetic, on the 5k case;
//! * `scaling`: value + gradient (f64) on 1k, 5k and 20k faces (the shared face scans
//!   `face-reference` vs `face-rage` when present, else icospheres of similar sizes), plus the
//!   Anny body refined once by Loop subdivision (106 768 faces, about 2·10¹⁰ pairs, minutes per
//!   evaluation) when `ELASTICA_BENCH_100K=1`;
//! * `threads`: value + gradient (f64) on the 5k case, one and two threads (`1t`, `2t`);
//! * `truncation`: value + gradient (f64) of the Anny body (pose p00 against p01, 26 692 faces
//!   each, metres; `../shared/data/anny` when present, else the shipped `data/anny`): exact, and
//!   truncated at τ = 10⁻¹² for σ ∈ {0.4, 0.1, 0.025} (`s0.4 t1e-12`, …); elements are all `|S|·(|S| + |T|)` pairs,
//!   so elements/s is the effective pair rate. The exact cost does not depend on σ, so it is
//!   timed once (σ = 0.1). The refined body at σ = 0.025 truncated is in this group too.
//!
//! After criterion, `pair_stats` of every truncated case is printed (pair reduction and the
//! certified bound on |ΔD| relative to D), and a final interleaved loop prints pairs/s/core by
//! wall time and by the worker thread's CPU time (robust on a shared machine), the two-thread
//! speed-up and the HVP/gradient ratio (dual numbers) of the scaling cases, in the same run.

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use autodiff::{Dual, Scalar, Tape};
use criterion::{BenchmarkGroup, Criterion, SamplingMode, Throughput, measurement::WallTime};
use elastica::energy::varifold::{
    Precision, VarifoldParams, VarifoldTarget, inner_product, pair_stats,
    varifold_distance_from_positions,
};
use elastica::mesh::generators::{Axis, bend, icosphere};
use elastica::mesh::geometry::FaceIndex;
use elastica::mesh::remesh::subdivide_loop;
use elastica::mesh::{Mesh, read_mesh};

/// A source against a prepared target.
struct Case {
    name: String,
    source: Mesh,
    target_mesh: Mesh,
    faces: FaceIndex,
    x: Vec<f64>,
    target: VarifoldTarget,
    /// `|S|·(|S| + |T|)`.
    pairs: u64,
}

impl Case {
    fn new(name: String, source: Mesh, target_mesh: Mesh, params: VarifoldParams) -> Self {
        let (fs, ft) = (source.n_faces() as u64, target_mesh.n_faces() as u64);
        Case {
            name,
            faces: FaceIndex::new(&source.faces, source.n_vertices()).expect("valid source"),
            x: source.positions_flat(),
            target: VarifoldTarget::new(&target_mesh, params).expect("valid target"),
            source,
            target_mesh,
            pairs: fs * (fs + ft),
        }
    }

    /// The same meshes under other parameters.
    fn with_params(&self, name: String, params: VarifoldParams) -> Self {
        Case::new(name, self.source.clone(), self.target_mesh.clone(), params)
    }

    fn params(&self) -> &VarifoldParams {
        self.target.params()
    }
}

fn face_scans(n: usize) -> Option<(Mesh, Mesh)> {
    let dir = PathBuf::from("/work/shared/data/h2sm-testdata/faces_decimated");
    let read = |name: &str| read_mesh(dir.join(format!("face-{name}_dec{n}.ply"))).ok();
    Some((read("reference")?, read("rage")?))
}

/// The 1k, 5k and 20k cases, σ = 0.1 · the source's bounding-box diagonal.
fn scaling_cases() -> Vec<Case> {
    [(1000, 3), (5000, 4), (20000, 5)]
        .into_iter()
        .map(|(n, level)| {
            let (label, source, target) = match face_scans(n) {
                Some((s, t)) => ("face", s, t),
                None => {
                    let sphere = icosphere(level, 1.0);
                    ("icosphere", sphere.clone(), bend(&sphere, Axis::X, 0.8))
                }
            };
            let params = VarifoldParams::new(0.1 * source.diagonal());
            let name = format!("{label} {}x{}", source.n_faces(), target.n_faces());
            Case::new(name, source, target, params)
        })
        .collect()
}

/// Pose p00 and p01 of the full-resolution Anny body s00.
fn body() -> (Mesh, Mesh) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let shared = root.join("../shared/data/anny/grid_full");
    let dir = if shared.join("s00_p00.ply").is_file() {
        shared
    } else {
        root.join("data/anny")
    };
    let read = |pose: &str| {
        let path = dir.join(format!("s00_{pose}.ply"));
        read_mesh(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
    };
    (read("p00"), read("p01"))
}

/// `D` and `∂D/∂x` on scalar `T` (seeded with tangent `v` on duals).
fn evaluate<T: Scalar>(case: &Case, tape: &mut Tape<T>, x: &[T], grad: &mut [T]) -> T {
    tape.clear();
    let q = tape.var(case.faces.n_vertices(), 3, x);
    let d = varifold_distance_from_positions(q, &case.faces, &case.target);
    tape.backward(d);
    tape.grad_into(q, grad);
    d.item()
}

/// `D` alone: `⟨S,S⟩ − 2⟨S,T⟩ + ⟨T,T⟩` with the cached `⟨T,T⟩`, no gradient pass.
fn value_only(case: &Case) -> f64 {
    let params = case.params();
    let ss = inner_product(&case.source, &case.source, params).expect("valid source");
    let st = inner_product(&case.source, &case.target_mesh, params).expect("valid meshes");
    ss - 2.0 * st + case.target.self_term()
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool")
}

/// Benchmarks value + gradient of `case` on `pool`, `elements` pairs per evaluation.
fn bench_gradient(
    group: &mut BenchmarkGroup<'_, WallTime>,
    name: &str,
    case: &Case,
    pool: &rayon::ThreadPool,
    elements: u64,
) {
    group.throughput(Throughput::Elements(elements));
    let (mut tape, mut grad) = (Tape::<f64>::new(), vec![0.0; case.x.len()]);
    group.bench_function(name, |b| {
        pool.install(|| b.iter(|| black_box(evaluate(case, &mut tape, &case.x, &mut grad))))
    });
}

/// A group of long benchmarks: 10 samples of equal iteration counts.
fn group<'c>(criterion: &'c mut Criterion, name: &str) -> BenchmarkGroup<'c, WallTime> {
    let mut group = criterion.benchmark_group(name);
    group
        .sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(5));
    group
}

fn main() {
    let mut criterion = Criterion::default().configure_from_args();
    let single = pool(1);
    let double = pool(2);
    let scaling = scaling_cases();
    let mid = &scaling[1];

    let mut g = group(&mut criterion, "varifold precision");
    for (label, precision) in [("f64", Precision::F64), ("f32", Precision::F32)] {
        let params = VarifoldParams {
            precision,
            ..*mid.params()
        };
        let case = mid.with_params(mid.name.clone(), params);
        g.throughput(Throughput::Elements(case.pairs));
        g.bench_function(format!("{}/{label} value", case.name), |b| {
            single.install(|| b.iter(|| black_box(value_only(&case))))
        });
        bench_gradient(
            &mut g,
            &format!("{}/{label} value+grad", case.name),
            &case,
            &single,
            case.pairs,
        );
    }
    g.finish();

    let large = std::env::var("ELASTICA_BENCH_100K").is_ok_and(|v| v == "1");
    let (p00, p01) = body();
    let (fine0, fine1) = (subdivide_loop(&p00).mesh, subdivide_loop(&p01).mesh);
    let mut g = group(&mut criterion, "varifold scaling");
    for case in &scaling {
        bench_gradient(&mut g, &case.name, case, &single, case.pairs);
    }
    if large {
        let name = format!("anny-loop {}", fine0.n_faces());
        let case = Case::new(name, fine0.clone(), fine1.clone(), VarifoldParams::new(0.1));
        bench_gradient(&mut g, &case.name, &case, &single, case.pairs);
    } else {
        eprintln!("note: the 107k-face exact case runs with ELASTICA_BENCH_100K=1");
    }
    g.finish();

    let mut g = group(&mut criterion, "varifold threads");
    for (threads, pool) in [(1, &single), (2, &double)] {
        let name = format!("{}/{threads}t", mid.name);
        bench_gradient(&mut g, &name, mid, pool, mid.pairs);
    }
    g.finish();

    let label = format!("anny {}", p00.n_faces());
    let exact = Case::new(
        format!("{label}/exact"),
        p00.clone(),
        p01.clone(),
        VarifoldParams::new(0.1),
    );
    let mut truncated: Vec<Case> = [0.4, 0.1, 0.025]
        .into_iter()
        .map(|sigma| {
            let params = VarifoldParams {
                truncation: 1e-12,
                ..VarifoldParams::new(sigma)
            };
            exact.with_params(format!("{label}/s{sigma} t1e-12"), params)
        })
        .collect();
    let fine = format!("anny-loop {}", fine0.n_faces());
    truncated.push(Case::new(
        format!("{fine}/s0.025 t1e-12"),
        fine0,
        fine1,
        VarifoldParams {
            truncation: 1e-12,
            ..VarifoldParams::new(0.025)
        },
    ));
    let mut g = group(&mut criterion, "varifold truncation");
    for case in std::iter::once(&exact).chain(&truncated) {
        bench_gradient(&mut g, &case.name, case, &single, case.pairs);
    }
    g.finish();
    criterion.final_summary();

    println!(
        "\ntruncation (pair_stats): pairs total / covered (kernel evaluations), certified bound \
         on |ΔD| / D"
    );
    for case in &truncated {
        let stats = pair_stats(&case.source, &case.target_mesh, case.params()).expect("stats");
        let d = single.install(|| value_only(case));
        println!(
            "{:>44}: {:.3e} / {:.3e} = {:.2}x ({:.3e}); bound {:.2e}",
            case.name,
            stats.total as f64,
            stats.covered as f64,
            stats.total as f64 / stats.covered.max(1) as f64,
            stats.evaluated as f64,
            stats.dropped_bound / d.abs()
        );
    }

    // one interleaved run: 1 vs 2 threads, gradient vs HVP
    println!("\npairs per evaluation = |S|·(|S| + |T|); per-core figures on one thread, by wall");
    println!("time and by the thread's CPU time (the machine is shared)");
    for case in &scaling {
        let (mut tape, mut dtape) = (Tape::<f64>::new(), Tape::<Dual<f64>>::new());
        let mut grad = vec![0.0; case.x.len()];
        let xd: Vec<Dual<f64>> = case.x.iter().map(|&a| Dual::new(a, 1.0)).collect();
        let mut dgrad = vec![Dual::new(0.0, 0.0); case.x.len()];
        let reps = (4e8 / case.pairs as f64).ceil().max(1.0) as usize;
        // (wall seconds, CPU seconds of the calling thread) per evaluation
        let time = |f: &mut dyn FnMut()| {
            let (start, cpu) = (Instant::now(), thread_cpu_seconds());
            for _ in 0..reps {
                f();
            }
            let cpu = thread_cpu_seconds()
                .zip(cpu)
                .map(|(b, a)| (b - a) / reps as f64);
            (start.elapsed().as_secs_f64() / reps as f64, cpu)
        };
        let (one, one_cpu) = single.install(|| {
            time(&mut || {
                black_box(evaluate(case, &mut tape, &case.x, &mut grad));
            })
        });
        let (two, _) = double.install(|| {
            time(&mut || {
                black_box(evaluate(case, &mut tape, &case.x, &mut grad));
            })
        });
        let (hvp, _) = single.install(|| {
            time(&mut || {
                black_box(evaluate(case, &mut dtape, &xd, &mut dgrad));
            })
        });
        let per_cpu = one_cpu.map_or("n/a".to_string(), |c| {
            format!("{:.3e}", case.pairs as f64 / c)
        });
        println!(
            "{:>22}: value+gradient {one:.3e} s; pairs/s/core {:.3e} (wall), {per_cpu} (CPU); \
             2 threads {:.2}x faster; HVP/gradient {:.2}",
            case.name,
            case.pairs as f64 / one,
            one / two,
            hvp / one
        );
    }
}

/// CPU time of the calling thread (Linux `/proc/thread-self/schedstat`, first field in ns).
fn thread_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = stat.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}
