//! Summaries of a sweep's results, per group of parameter values.

use super::engine::{RunResult, RunStatus};
use super::spec::ParamValue;
use serde::Serialize;
use std::collections::{BTreeMap, HashMap};

/// Statistics of one metric over a group's finite values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MetricSummary {
    /// Number of finite values.
    pub count: u64,
    /// Mean of the finite values (NaN if none).
    pub mean: f64,
    /// Median (linear interpolation between order statistics).
    pub p50: f64,
    /// 95th percentile (same interpolation).
    pub p95: f64,
    /// Largest finite value.
    pub max: f64,
}

/// The summary of one group: the runs sharing the values of the group-by
/// parameters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroupSummary {
    /// The group-by parameters' values.
    pub group: BTreeMap<String, ParamValue>,
    /// Runs in the group.
    pub runs: u64,
    /// Fraction of runs that ended [`RunStatus::Ok`] with every metric finite.
    pub finite_fraction: f64,
    /// Fraction of runs that are finite and within every limit.
    pub within_limits_fraction: f64,
    /// Per-metric statistics.
    pub metrics: BTreeMap<String, MetricSummary>,
}

/// Percentile `p ∈ [0, 1]` of sorted values, `x[h]` interpolated at
/// `h = (n − 1)p` (Hyndman & Fan type 7, numpy's default).
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * p;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

fn summarize_values(mut v: Vec<f64>) -> MetricSummary {
    v.retain(|x| x.is_finite());
    v.sort_by(f64::total_cmp);
    let n = v.len();
    MetricSummary {
        count: n as u64,
        mean: if n == 0 {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / n as f64
        },
        p50: percentile(&v, 0.5),
        p95: percentile(&v, 0.95),
        max: v.last().copied().unwrap_or(f64::NAN),
    }
}

/// Whether a run ended `Ok` with every metric finite.
pub fn is_finite(r: &RunResult) -> bool {
    r.status == RunStatus::Ok && r.metrics.values().all(|v| v.is_finite())
}

/// Whether a run is finite and every limited metric is present and at most
/// its limit.
pub fn within_limits(r: &RunResult, limits: &BTreeMap<String, f64>) -> bool {
    is_finite(r)
        && limits
            .iter()
            .all(|(m, max)| r.metrics.get(m).is_some_and(|v| v <= max))
}

/// Summaries per group of `group_by` values, groups in order of their first
/// run's index (results are sorted by index first).
pub fn summarize(
    results: &[RunResult],
    group_by: &[String],
    limits: &BTreeMap<String, f64>,
) -> Vec<GroupSummary> {
    let mut sorted: Vec<&RunResult> = results.iter().collect();
    sorted.sort_by_key(|r| r.index);
    let mut order: Vec<(BTreeMap<String, ParamValue>, Vec<&RunResult>)> = Vec::new();
    let mut slot: HashMap<String, usize> = HashMap::new();
    for r in sorted {
        let group: BTreeMap<String, ParamValue> = group_by
            .iter()
            .filter_map(|g| r.params.get(g).map(|v| (g.clone(), v.clone())))
            .collect();
        let key = serde_json::to_string(&group).expect("parameter values serialize");
        let i = *slot.entry(key).or_insert_with(|| {
            order.push((group, Vec::new()));
            order.len() - 1
        });
        order[i].1.push(r);
    }
    order
        .into_iter()
        .map(|(group, runs)| {
            let n = runs.len() as f64;
            let mut values: BTreeMap<String, Vec<f64>> = BTreeMap::new();
            for r in &runs {
                for (m, v) in &r.metrics {
                    values.entry(m.clone()).or_default().push(*v);
                }
            }
            GroupSummary {
                group,
                runs: runs.len() as u64,
                finite_fraction: runs.iter().filter(|r| is_finite(r)).count() as f64 / n,
                within_limits_fraction: runs.iter().filter(|r| within_limits(r, limits)).count()
                    as f64
                    / n,
                metrics: values
                    .into_iter()
                    .map(|(m, v)| (m, summarize_values(v)))
                    .collect(),
            }
        })
        .collect()
}

/// The summaries as a Markdown table: one row per group and metric.
pub fn to_markdown(summaries: &[GroupSummary]) -> String {
    let mut s = String::from(
        "| group | runs | finite | within limits | metric | mean | p50 | p95 | max |\n\
         |---|---:|---:|---:|---|---:|---:|---:|---:|\n",
    );
    for g in summaries {
        let name = if g.group.is_empty() {
            "all".to_string()
        } else {
            g.group
                .iter()
                .map(|(k, v)| format!("{k}={v}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        for (m, ms) in &g.metrics {
            s.push_str(&format!(
                "| {name} | {} | {:.3} | {:.3} | {m} | {:.4e} | {:.4e} | {:.4e} | {:.4e} |\n",
                g.runs,
                g.finite_fraction,
                g.within_limits_fraction,
                ms.mean,
                ms.p50,
                ms.p95,
                ms.max
            ));
        }
    }
    s
}
