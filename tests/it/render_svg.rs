//! Objective plots as SVG: well-formed XML, one curve per stage, escaped labels, errors.

use elastica::Error;
use elastica::render::{DrawProblem, Series, energy_svg, energy_svg_text};

fn series(label: &str, values: impl IntoIterator<Item = f64>) -> Series {
    Series {
        label: label.to_owned(),
        values: values.into_iter().collect(),
    }
}

/// Checks that start and end tags nest and returns the element names in document order.
fn elements(svg: &str) -> Vec<String> {
    let mut open: Vec<String> = Vec::new();
    let mut names = Vec::new();
    let mut rest = svg;
    while let Some(start) = rest.find('<') {
        let end = start + rest[start..].find('>').expect("unterminated tag");
        let tag = &rest[start + 1..end];
        assert!(!rest[..start].contains('>'), "stray '>' in text");
        rest = &rest[end + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(open.pop().as_deref(), Some(name), "mismatched </{name}>");
            continue;
        }
        let name: String = tag
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric())
            .collect();
        assert!(!name.is_empty(), "bad tag <{tag}>");
        // attribute values are quoted and contain no raw markup
        assert_eq!(
            tag.matches('"').count() % 2,
            0,
            "unbalanced quotes in <{tag}>"
        );
        assert!(!tag.contains('<') && !tag.contains('&') || tag.contains("&amp;"));
        if !tag.ends_with('/') {
            open.push(name.clone());
        }
        names.push(name);
    }
    assert!(open.is_empty(), "unclosed {open:?}");
    assert!(!rest.contains('>'));
    names
}

#[test]
fn stages_are_curves_with_escaped_labels() {
    let stages = [
        series(
            "coarse <σ=1> & \"warm\"",
            (0..30).map(|i| 100.0 / (1.0 + i as f64)),
        ),
        series("fine's", (0..20).map(|i| 3.0 - 0.1 * i as f64)),
        series("polish", [1.2]),
    ];
    let svg = energy_svg_text(&stages, "geodesic <s00 → s01>").unwrap();
    assert!(svg.starts_with("<svg"));
    let names = elements(&svg);
    assert_eq!(names.iter().filter(|n| *n == "polyline").count(), 3);
    assert_eq!(names[0], "svg");
    assert!(svg.contains("coarse &lt;σ=1&gt; &amp; &quot;warm&quot;"));
    assert!(svg.contains("fine&apos;s"));
    assert!(svg.contains("geodesic &lt;s00 → s01&gt;"));
    // every text is outside of tags only in escaped form
    assert!(!svg.contains("<σ") && !svg.contains("& "));
    // values from 100 down to 1.2 span under two decades: linear axis
    assert!(svg.contains(">objective<"));
}

#[test]
fn wide_positive_range_gets_a_log_axis() {
    let stages = [series(
        "lbfgs",
        (0..50).map(|i| 10f64.powf(2.0 - 0.1 * i as f64)),
    )];
    let svg = energy_svg_text(&stages, "decay").unwrap();
    elements(&svg);
    assert!(svg.contains("objective (log scale)"));
    for decade in [">100<", ">1<", ">0.001<"] {
        assert!(svg.contains(decade), "tick {decade}");
    }
    // a non-positive value forces a linear axis
    let stages = [series("x", [1e3, 1.0, 0.0])];
    assert!(!energy_svg_text(&stages, "t").unwrap().contains("log scale"));
}

#[test]
fn writes_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("energy.svg");
    energy_svg(&[series("a", [3.0, 2.0, 2.5])], &path, "t").unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(
        elements(&text).iter().filter(|n| *n == "polyline").count(),
        1
    );
}

#[test]
fn bad_series_are_typed_errors() {
    assert_eq!(energy_svg_text(&[], "t"), Err(DrawProblem::NoValues));
    assert_eq!(
        energy_svg_text(&[series("a", []), series("b", [])], "t"),
        Err(DrawProblem::NoValues)
    );
    assert_eq!(
        energy_svg_text(&[series("a", [1.0]), series("b", [2.0, f64::NAN])], "t"),
        Err(DrawProblem::NonFiniteValue {
            series: 1,
            index: 1
        })
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("energy.svg");
    let result = energy_svg(&[series("a", [f64::INFINITY])], &path, "t");
    assert!(matches!(
        result,
        Err(Error::Draw {
            problem: DrawProblem::NonFiniteValue {
                series: 0,
                index: 0
            },
            ..
        })
    ));
    assert!(!path.exists());
}

/// Stage names sit in the legend, numbered; over the plot only the numbers, and only where a
/// stage is wide enough, so that they never overlap (issue 13, item 8).
#[test]
fn stage_numbers_over_the_plot_never_overlap() {
    let mut stages: Vec<Series> = (0..12)
        .map(|k| series(&format!("stage {k}: sigma 0.1 lambda 1e8"), [1.0, 0.9]))
        .collect();
    stages.push(series("long", (0..400).map(|i| 1.0 / (1.0 + i as f64))));
    let svg = energy_svg_text(&stages, "t").unwrap();
    let numbers: Vec<f64> = svg
        .lines()
        .filter(|l| l.starts_with("<text") && l.contains("y=\"58.0\""))
        .map(|l| {
            let x = l.split("x=\"").nth(1).unwrap().split('"').next().unwrap();
            x.parse().unwrap()
        })
        .collect();
    assert!(numbers.len() >= 2 && numbers.len() < 13, "{numbers:?}");
    assert!(
        numbers.windows(2).all(|w| w[1] - w[0] >= 16.0),
        "{numbers:?}"
    );
    assert!(svg.contains(">13  long<"), "the legend numbers every stage");
    assert!(svg.contains(">1  stage 0: sigma 0.1 lambda 1e8<"));
}
