//! Retrieval scores of a distance matrix (thesis §4.4.1, as in the Princeton Shape Benchmark).
//!
//! Each item is a query; the other `n − 1` items are ranked by increasing distance (ties by
//! index). For a query of class `C` with `K = |C| − 1` other members:
//!
//! * nearest neighbour `NN` = 1 if the first retrieved item is in `C`;
//! * first tier `FT` = (members of `C` among the first `K` retrieved) / `K`;
//! * second tier `ST` = (members of `C` among the first `2K` retrieved) / `K`.
//!
//! Scores are means over the queries, in percent; `FT` and `ST` are averaged over the queries
//! whose class has another member (`K ≥ 1`). The confusion matrix counts, for each true class,
//! the classes of the queries' nearest neighbours.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::error::Error;
use crate::retrieval::DistanceMatrix;

/// The scores of one class (or of all queries), in percent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ClassScores {
    /// Number of queries (members of the class).
    pub n: usize,
    pub nn: f64,
    pub ft: f64,
    pub st: f64,
}

/// NN / FT / ST overall and per class, and the nearest-neighbour confusion matrix.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Scores {
    #[serde(flatten)]
    pub overall: ClassScores,
    /// Class names, sorted.
    pub classes: Vec<String>,
    pub per_class: BTreeMap<String, ClassScores>,
    /// `confusion[a][b]`: queries of class `a` whose nearest neighbour is of class `b`.
    pub confusion: Vec<Vec<usize>>,
}

/// Per-query `(nn, ft, st)` as fractions (`ft`, `st` `None` for a singleton class).
type QueryScores = (f64, Option<(f64, f64)>);

/// The scores of `queries` (percent).
fn mean(queries: &[QueryScores]) -> ClassScores {
    let n = queries.len();
    let tiers: Vec<(f64, f64)> = queries.iter().filter_map(|q| q.1).collect();
    let avg = |sum: f64, count: usize| {
        if count == 0 {
            0.0
        } else {
            100.0 * sum / count as f64
        }
    };
    ClassScores {
        n,
        nn: avg(queries.iter().map(|q| q.0).sum(), n),
        ft: avg(tiers.iter().map(|t| t.0).sum(), tiers.len()),
        st: avg(tiers.iter().map(|t| t.1).sum(), tiers.len()),
    }
}

/// The class names (sorted) and each item's class index.
pub fn classes(labels: &[String]) -> (Vec<String>, Vec<usize>) {
    let mut names: Vec<String> = labels.to_vec();
    names.sort();
    names.dedup();
    let index = labels
        .iter()
        .map(|l| names.binary_search(l).unwrap_or_default())
        .collect();
    (names, index)
}

impl Scores {
    /// The scores of `distances` for `labels` (one per item). `Err` if the counts differ, there
    /// are fewer than two items, or all labels are equal.
    pub fn new(distances: &DistanceMatrix, labels: &[String]) -> Result<Self, Error> {
        let n = distances.n();
        let bad = |message: String| Error::BadParameter {
            name: "labels".to_string(),
            message,
        };
        if labels.len() != n {
            return Err(bad(format!("{} labels for {n} items", labels.len())));
        }
        let (names, class) = classes(labels);
        if names.len() < 2 {
            return Err(bad(format!(
                "all {n} items have the label {:?}; retrieval needs at least two classes",
                labels.first().map(String::as_str).unwrap_or_default()
            )));
        }
        let sizes = class.iter().fold(vec![0usize; names.len()], |mut s, &c| {
            s[c] += 1;
            s
        });
        let mut confusion = vec![vec![0; names.len()]; names.len()];
        let queries: Vec<QueryScores> = (0..n)
            .map(|q| {
                let mut others: Vec<usize> = (0..n).filter(|&j| j != q).collect();
                others.sort_by(|&a, &b| distances.get(q, a).total_cmp(&distances.get(q, b)));
                let same = |j: &&usize| class[**j] == class[q];
                confusion[class[q]][class[others[0]]] += 1;
                let k = sizes[class[q]] - 1;
                let hits = |m: usize| others.iter().take(m).filter(same).count() as f64;
                let nn = f64::from(u8::from(class[others[0]] == class[q]));
                (
                    nn,
                    (k > 0).then(|| (hits(k) / k as f64, hits(2 * k) / k as f64)),
                )
            })
            .collect();
        let per_class = names
            .iter()
            .enumerate()
            .map(|(c, name)| {
                let members: Vec<QueryScores> = (0..n)
                    .filter(|&q| class[q] == c)
                    .map(|q| queries[q])
                    .collect();
                (name.clone(), mean(&members))
            })
            .collect();
        Ok(Scores {
            overall: mean(&queries),
            classes: names,
            per_class,
            confusion,
        })
    }
}
