//! `elastica bench --json --quick`: the last stdout line is one JSON object with every key of
//! the benchmark report, finite and in a sane range (no timing assertions beyond sanity).

use std::process::Command;

/// Keys whose values are rates, times or ratios: finite and > 0.
const POSITIVE: [&str; 23] = [
    "fma_gflops_per_core",
    "fma_f32_gflops_per_core",
    "fma_f64_lane_ops_per_s_per_core",
    "fma_f32_lane_ops_per_s_per_core",
    "varifold_f64_pairs_per_s_per_core",
    "varifold_f32_pairs_per_s_per_core",
    "varifold_two_thread_speedup",
    "varifold_f64_fma_slots_per_pair",
    "varifold_f32_fma_slots_per_pair",
    "varifold_f64_seconds",
    "varifold_f32_seconds",
    "varifold_f64_wall_seconds",
    "varifold_f64_two_thread_seconds",
    "truncation_pair_reduction_sigma_0_025",
    "truncation_exact_seconds",
    "truncation_truncated_seconds",
    "h2_grad_over_value",
    "hvp_over_grad",
    "h2_value_seconds",
    "h2_grad_seconds",
    "h2_hvp_seconds",
    "seconds",
    "varifold_pairs_per_evaluation",
];

/// Relative errors: finite, ≥ 0 and below 1e-6 (τ = 1e-12 drops only negligible pairs).
const ERRORS: [&str; 4] = [
    "truncation_rel_error_sigma_0_025",
    "truncation_rel_error_value_sigma_0_025",
    "truncation_rel_error_gradient_sigma_0_025",
    "truncation_rel_bound_sigma_0_025",
];

#[test]
fn quick_bench_reports_every_figure() {
    let output = Command::new(env!("CARGO_BIN_EXE_elastica"))
        .args(["bench", "--json", "--quick", "--quiet"])
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let stdout = String::from_utf8(output.stdout).unwrap();
    let report: serde_json::Value =
        serde_json::from_str(stdout.lines().last().expect("no output")).unwrap();
    let number = |key: &str| {
        let value = report[key]
            .as_f64()
            .unwrap_or_else(|| panic!("{key} missing or not a number in {report}"));
        assert!(value.is_finite(), "{key} = {value}");
        value
    };

    for key in POSITIVE {
        assert!(number(key) > 0.0, "{key} = {}", number(key));
    }
    for key in ERRORS {
        let e = number(key);
        assert!((0.0..1e-6).contains(&e), "{key} = {e}");
    }
    assert!(number("fma_gflops_per_core") > 0.1);
    assert!(number("truncation_pair_reduction_sigma_0_025") >= 1.0);
    assert_eq!(
        number("truncation_rel_error_sigma_0_025"),
        number("truncation_rel_error_value_sigma_0_025")
            .max(number("truncation_rel_error_gradient_sigma_0_025"))
    );
    // f32 lanes are twice as many per vector, so their rate is not below the f64 rate
    assert!(number("fma_f32_lane_ops_per_s_per_core") > number("fma_f64_lane_ops_per_s_per_core"));
    // one FMA lane-op is 2 flops
    let gflops = 2.0 * number("fma_f64_lane_ops_per_s_per_core") / 1e9;
    assert!((number("fma_gflops_per_core") - gflops).abs() <= 1e-9 * gflops);
    assert!(number("varifold_f32_rel_error") < 1e-3);
    // kernel evaluations ≤ covered pairs ≤ total: the self term evaluates a pair for both orders
    assert!(number("truncation_pairs_evaluated") <= number("truncation_pairs_covered"));
    assert!(number("truncation_pairs_covered") <= number("truncation_pairs_total"));
    assert!(number("truncation_pairs_evaluated") >= 1.0);
    assert!(
        number("truncation_evaluation_reduction_sigma_0_025")
            >= number("truncation_pair_reduction_sigma_0_025")
    );
    assert_eq!(report["quick"], true);
    assert_eq!(report["h2_frames"], 10);
    assert!(number("h2_vertices") >= 1000.0);
    assert!(number("threads") >= 1.0);
    for key in ["avx2", "fma"] {
        assert!(report[key].is_boolean(), "{key} in {report}");
    }
    let clock = report["varifold_clock"].as_str().expect("varifold_clock");
    assert!(clock == "thread-cpu" || clock == "wall", "{clock}");
    let path = report["fma_path"].as_str().expect("fma_path");
    assert!(path == "avx2+fma" || path == "mul+add", "{path}");
    if path == "avx2+fma" {
        assert_eq!(report["avx2"], true);
        assert_eq!(report["fma"], true);
    }
}
