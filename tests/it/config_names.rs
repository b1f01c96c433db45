//! The parameter names: every kernel, precision, discretisation and pre-alignment name of a
//! configuration file parses to the library's value and is written back with the same spelling;
//! configuration files of earlier versions still parse; a bad name is an error that names the
//! key and the accepted names.

use clap::ValueEnum;
use elastica::config::{Config, ConfigError};
use elastica::energy::Discretization;
use elastica::energy::varifold::{OrientationKernel, OrientationKind, Precision, SpatialKernel};
use elastica::problem::matching::FidelityStage;
use elastica::problem::prealign::Prealign;

/// The clap names of an enum, in order.
fn names<T: ValueEnum>() -> Vec<String> {
    T::value_variants()
        .iter()
        .map(|v| v.to_possible_value().unwrap().get_name().to_string())
        .collect()
}

/// `text` parses; its TOML form parses back to the same configuration and holds `line`.
fn round_trip(text: &str, line: &str) -> Config {
    let config = Config::parse(text).unwrap_or_else(|e| panic!("{text}: {e}"));
    config.validate().unwrap();
    let toml = config.to_toml();
    assert!(toml.lines().any(|l| l == line), "{line:?} not in\n{toml}");
    assert_eq!(Config::parse(&toml).unwrap(), config);
    config
}

#[test]
fn every_name_round_trips_with_its_spelling() {
    // The spellings of the configuration files and flags of earlier versions.
    assert_eq!(
        names::<OrientationKind>(),
        [
            "current",
            "absolute",
            "unoriented",
            "oriented",
            "unoriented-gaussian",
            "constant"
        ]
    );
    assert_eq!(names::<SpatialKernel>(), ["gaussian", "cauchy"]);
    assert_eq!(names::<Precision>(), ["f64", "f32"]);
    assert_eq!(names::<Discretization>(), ["standard", "reference"]);
    assert_eq!(names::<Prealign>(), ["none", "rigid", "similarity"]);

    for (kind, name) in OrientationKind::value_variants()
        .iter()
        .zip(names::<OrientationKind>())
    {
        let line = format!("kernel = \"{name}\"");
        let config = round_trip(&format!("[varifold]\n{line}\nsigma_n = 0.25\n"), &line);
        assert_eq!(config.varifold.kernel, *kind);
        let orientation = config.varifold_params(0.1).orientation;
        assert_eq!(orientation.kind(), *kind);
        let expected = match kind {
            OrientationKind::Oriented => OrientationKernel::Oriented { sigma_n: 0.25 },
            OrientationKind::UnorientedGaussian => {
                OrientationKernel::UnorientedGaussian { sigma_n: 0.25 }
            }
            _ => orientation,
        };
        assert_eq!(orientation, expected, "{name}");
        assert_eq!(
            orientation.sigma_n().is_some(),
            kind.uses_sigma_n(),
            "{name}"
        );
    }
    for (spatial, name) in SpatialKernel::value_variants()
        .iter()
        .zip(names::<SpatialKernel>())
    {
        let line = format!("spatial = \"{name}\"");
        let config = round_trip(&format!("[varifold]\n{line}\n"), &line);
        assert_eq!(config.varifold_params(0.1).spatial, *spatial);
    }
    for (precision, name) in Precision::value_variants().iter().zip(names::<Precision>()) {
        let line = format!("precision = \"{name}\"");
        let config = round_trip(&format!("[varifold]\n{line}\n"), &line);
        assert_eq!(config.varifold_params(0.1).precision, *precision);
    }
    for (mode, name) in Discretization::value_variants()
        .iter()
        .zip(names::<Discretization>())
    {
        let line = format!("discretization = \"{name}\"");
        let config = round_trip(&format!("{line}\n"), &line);
        assert_eq!(config.discretization, *mode);
        assert_eq!(config.varifold_params(0.1).discretization, *mode);
        assert_eq!(mode.to_string(), name);
        assert_eq!(name.parse::<Discretization>().unwrap(), *mode);
    }
    for (mode, name) in Prealign::value_variants().iter().zip(names::<Prealign>()) {
        let line = format!("prealign = \"{name}\"");
        let config = round_trip(&format!("[matching]\n{line}\n"), &line);
        assert_eq!(config.matching.prealign, *mode);
        assert_eq!(name.parse::<Prealign>().unwrap(), *mode);
    }
}

/// `elastica config --print-defaults` of the version before the names moved to the library
/// (varifold truncation 0 then, and a fourth matching stage σ = 0.025, λ = 1e8): it still
/// parses, to the same values.
const EARLIER_DEFAULTS: &str = include_str!("../data/config_before_issue_11.toml");

#[test]
fn earlier_config_files_parse() {
    let config = Config::parse(EARLIER_DEFAULTS).unwrap();
    config.validate().unwrap();
    let mut expected = Config::default();
    expected.varifold.truncation = 0.0;
    expected.geodesic.solver.max_iterations = 500;
    expected.geodesic.solver.max_evaluations = 2000;
    expected.matching.stages.push(FidelityStage {
        sigma: 0.025,
        lambda: 1e8,
    });
    assert_eq!(config, expected);

    // The σ_n of the oriented kernels is its own key, next to the kernel's name.
    let config = Config::parse("[varifold]\nkernel = \"oriented\"\nsigma_n = 0.5\n").unwrap();
    assert_eq!(
        config.varifold_params(0.2).orientation,
        OrientationKernel::Oriented { sigma_n: 0.5 }
    );
    assert_eq!(
        config.matching().varifold,
        Some(config.varifold_params(1.0))
    );
    assert_eq!(config.mean().varifold, Some(config.varifold_params(1.0)));
}

/// A key left out keeps its section's default, also in a nested table: a partial
/// `[geodesic.solver]` keeps the geodesic's own stopping rule, not a bare solver section's.
#[test]
fn a_partial_section_keeps_the_other_defaults() {
    let config = Config::parse("[geodesic.solver]\nmemory = 20\n").unwrap();
    let mut expected = Config::default();
    expected.geodesic.solver.memory = 20;
    assert_eq!(config, expected);
    assert_eq!(config.geodesic.solver.ftol, 1e-15);
    let config = Config::parse("[[mean.stages]]\nsigma = 0.2\nlambda = 10.0\n").unwrap();
    assert_eq!(
        config.mean.stages,
        [FidelityStage {
            sigma: 0.2,
            lambda: 10.0
        }],
        "a list replaces the default list"
    );
}

#[test]
fn a_bad_name_is_named_with_the_accepted_ones() {
    let dir = tempfile::tempdir().unwrap();
    for (text, key, accepted) in [
        (
            "[varifold]\nkernel = \"orientated\"\n",
            "kernel",
            "`current`, `absolute`, `unoriented`, `oriented`, `unoriented-gaussian`, `constant`",
        ),
        (
            "[varifold]\nspatial = \"laplace\"\n",
            "spatial",
            "`gaussian` or `cauchy`",
        ),
        (
            "[varifold]\nprecision = \"f16\"\n",
            "precision",
            "`f64` or `f32`",
        ),
        (
            "discretization = \"midpoint\"\n",
            "discretization",
            "`standard` or `reference`",
        ),
    ] {
        let path = dir.path().join("bad.toml");
        std::fs::write(&path, text).unwrap();
        let error = Config::from_file(&path).unwrap_err();
        assert!(matches!(error, ConfigError::Parse { .. }), "{error:?}");
        let message = error.to_string();
        assert!(
            message.contains("bad.toml") && message.contains("unknown variant"),
            "{message}"
        );
        assert!(message.contains(accepted), "{key}: {message}");
        let line = text.lines().position(|l| l.starts_with(key)).unwrap() + 1;
        assert!(message.contains(&format!("line {line}")), "{message}");
    }
    // The library's parsers name the key and the accepted names.
    let message = "midpoint"
        .parse::<Discretization>()
        .unwrap_err()
        .to_string();
    assert_eq!(
        message,
        "invalid discretization: \"midpoint\" (expected standard or reference)"
    );
    let message = "sideways".parse::<Prealign>().unwrap_err().to_string();
    assert_eq!(
        message,
        "invalid prealign: \"sideways\" (expected none, rigid or similarity)"
    );
}
