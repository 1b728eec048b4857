//! The self-contained HTML report.
//!
//! One file, no network: styles are inline in a `<style>` element, figures
//! are inline SVG, and there is no script. Sections, in order:
//!
//! 0. for a claims run, the verdict table (`claims.csv`);
//! 1. the flights at a glance (status, duration, Lyapunov verdicts, links to
//!    the CSV and JSON files beside the report);
//! 2. the conditions of each run, every scalar field of its JSON summary
//!    (vehicle, gains, drag model, step, control mode, version, …);
//! 3. the tables (`table2`, `table3`, …) and the comparison table with its
//!    grouped-bar charts;
//! 4. per flight, its verdicts and figures.
//!
//! Every figure sits in `<figure class="plot" id="fig-<stem>">`, every table
//! in `<table class="data" id="table-<name>">`, so a test or a reader can
//! find them.

use std::fmt::Write as _;

use serde_json::Value;

use crate::figure::{self, Figure};
use crate::results::{FlightFiles, NamedTable, Results, Table};
use crate::verdict::{self, Verdict};
use crate::ReportError;
use flatloops_experiments::schema::{columns, files};

/// Settings of the report.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReportOptions {
    /// Title of the page; by default `flatloops results: <folder name>`.
    pub title: Option<String>,
    /// Version of the tool that made the results, shown in the header; by
    /// default this crate's version.
    pub version: Option<String>,
    /// The command that produced the folder, shown in the header.
    pub command: Option<String>,
    /// Include the figures (inline SVG).
    pub figures: bool,
    /// At most about this many points per curve in the inline figures.
    pub max_points: usize,
}

impl Default for ReportOptions {
    fn default() -> Self {
        ReportOptions {
            title: None,
            version: None,
            command: None,
            figures: true,
            max_points: 800,
        }
    }
}

const STYLE: &str = r#"
body{font-family:"DejaVu Sans",Verdana,Arial,sans-serif;margin:0 auto;max-width:1240px;padding:16px 24px;color:#1a1a1a;background:#fff;line-height:1.4}
h1{font-size:1.6em;margin:.3em 0}h2{font-size:1.3em;border-bottom:2px solid #ddd;padding-bottom:.2em;margin-top:1.6em}h3{font-size:1.1em}
table.data{border-collapse:collapse;margin:.6em 0;font-size:.9em}
table.data th,table.data td{border:1px solid #ccc;padding:3px 8px;text-align:right}
table.data th{background:#f0f3f7}table.data td.text,table.data th.text{text-align:left}
.ok{color:#0a7d2c;font-weight:bold}.bad{color:#b3261e;font-weight:bold}.na{color:#777}
figure.plot{margin:1em 0;padding:0}figure.plot svg{max-width:100%;height:auto;display:block;border:1px solid #eee}
figcaption{font-size:.9em;color:#444;margin-top:.3em}
.meta{color:#555;font-size:.9em}code{background:#f4f4f4;padding:0 3px}
nav a{margin-right:1em}
"#;

/// Renders the whole page.
pub fn render(res: &Results, opts: &ReportOptions) -> Result<String, ReportError> {
    let folder = res
        .dir
        .canonicalize()
        .unwrap_or_else(|_| res.dir.clone())
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| ".".into());
    let title = opts
        .title
        .clone()
        .unwrap_or_else(|| format!("flatloops results: {folder}"));
    let version = opts
        .version
        .clone()
        .unwrap_or_else(|| env!("CARGO_PKG_VERSION").to_owned());
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<h1>{}</h1>\n",
        esc(&title),
        esc(&title)
    );
    let _ = write!(
        h,
        "<p class=\"meta\">flatloops {} · folder <code>{}</code>",
        esc(&version),
        esc(&folder)
    );
    if let Some(c) = &opts.command {
        let _ = write!(h, " · command <code>{}</code>", esc(c));
    }
    h.push_str("</p>\n<nav>");
    if res.claims().is_some() {
        h.push_str("<a href=\"#claims\">Claims</a>");
    }
    if !res.flights.is_empty() {
        h.push_str("<a href=\"#flights\">Flights</a><a href=\"#conditions\">Conditions</a>");
    }
    if !res.tables.is_empty() || res.compare.is_some() {
        h.push_str("<a href=\"#tables\">Tables</a>");
    }
    for f in &res.flights {
        let _ = write!(
            h,
            "<a href=\"#flight-{}\">{}</a>",
            figure::sanitize(&f.name),
            esc(&f.name)
        );
    }
    h.push_str("</nav>\n");

    // A claims run leads with its verdict table.
    if let Some(c) = res.claims() {
        h.push_str("<h2 id=\"claims\">Claims and verdicts</h2>\n");
        named_table(&mut h, res, c);
    }
    if !res.flights.is_empty() {
        overview(&mut h, res);
        conditions(&mut h, res);
    }
    if !res.tables.is_empty() || res.compare.is_some() {
        h.push_str("<h2 id=\"tables\">Tables</h2>\n");
        for t in res.tables.iter().filter(|t| t.name != files::CLAIMS) {
            named_table(&mut h, res, t);
            if opts.figures && t.name == files::ROA {
                figure_html(&mut h, res, &Figure::for_roa(t))?;
            }
        }
        if let Some(c) = &res.compare {
            named_table(&mut h, res, c);
            if opts.figures {
                for fig in Figure::for_compare(c) {
                    figure_html(&mut h, res, &fig)?;
                }
            }
        }
    }
    for f in &res.flights {
        flight_section(&mut h, res, f, opts)?;
    }
    h.push_str("</body>\n</html>\n");
    Ok(h)
}

/// Escapes text for HTML content and attribute values.
pub fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            _ => o.push(c),
        }
    }
    o
}

/// A path relative to the results folder, with `/` separators, for a link.
fn rel(res: &Results, p: &std::path::Path) -> String {
    let r = p.strip_prefix(&res.dir).unwrap_or(p);
    r.components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join("/")
}

fn verdict_html(v: Option<&Verdict>) -> String {
    match v.and_then(|v| v.bound_held.map(|b| (b, v))) {
        Some((true, v)) => format!(
            "<span class=\"ok\">held</span> (max V/bound {})",
            fmt_num(v.max_ratio.unwrap_or(f64::NAN))
        ),
        Some((false, v)) => format!(
            "<span class=\"bad\">exceeded</span>{} (max V/bound {})",
            v.first_violation
                .map(|t| format!(" from t = {t:.3} s"))
                .unwrap_or_default(),
            fmt_num(v.max_ratio.unwrap_or(f64::NAN))
        ),
        None => "<span class=\"na\">no data</span>".into(),
    }
}

fn rate_html(v: Option<&Verdict>) -> String {
    match v.and_then(|v| v.rate_held.map(|d| (d, v))) {
        Some((true, _)) => "<span class=\"ok\">held</span>".into(),
        Some((false, v)) => format!(
            "<span class=\"bad\">failed</span>{}",
            v.first_rate_failure
                .map(|t| format!(" from t = {t:.3} s"))
                .unwrap_or_default()
        ),
        None => "<span class=\"na\">no data</span>".into(),
    }
}

fn window_html(v: Option<&Verdict>) -> String {
    let rate = v
        .and_then(|v| v.rate)
        .map(|r| format!("rate {r:.3}/s"))
        .unwrap_or_else(|| "rate unknown".into());
    match v.and_then(|v| v.judged_until) {
        Some(t) => format!("{rate}; judged until t = {t:.3} s"),
        None => format!("{rate}; judged over the whole flight"),
    }
}

/// The summary's own verdict for `which` (`paper` or `certificate`), if it
/// has one: the first boolean field named like `bound_held` or `held` of an
/// object called `which` anywhere under a key containing `lyapunov`.
fn summary_verdict(summary: Option<&Value>, which: &str) -> Option<bool> {
    fn find<'a>(v: &'a Value, key_has: &str) -> Option<&'a Value> {
        match v {
            Value::Object(m) => m.iter().find_map(|(k, x)| {
                if k.to_ascii_lowercase().contains(key_has) {
                    Some(x)
                } else {
                    find(x, key_has)
                }
            }),
            _ => None,
        }
    }
    let lyap = find(summary?, "lyapunov")?;
    let obj = lyap.get(which).or_else(|| {
        if which == "certificate" {
            lyap.get("cert")
        } else {
            None
        }
    })?;
    ["bound_held", "held", "holds"]
        .iter()
        .find_map(|k| obj.get(*k).and_then(Value::as_bool))
}

fn status_of(summary: Option<&Value>) -> String {
    match summary.and_then(|s| s.get("status")) {
        Some(Value::String(s)) => s.clone(),
        Some(Value::Object(m)) => m.keys().next().cloned().unwrap_or_default(),
        Some(v) => v.to_string(),
        None => String::new(),
    }
}

fn overview(h: &mut String, res: &Results) {
    h.push_str("<h2 id=\"flights\">Flights</h2>\n");
    h.push_str(
        "<p>The Lyapunov verdicts are checked here from each time series: \
         <em>bound</em> is V(t) ≤ V(0)·exp(−rate·t) at every sample, <em>rate</em> is \
         V̇ ≤ −rate·V (both to a relative 1e-6), judged over the transient: until V first falls \
         below 1e-4·V(0), after which round-off and the controller's hold leave an error floor. \
         The paper's V is eq. (32) with its claimed rate 2·k_min (eq. 38); the certificate is \
         the weighted form with its proven rate. Where the JSON summary states its own verdict \
         it is shown in brackets.</p>\n",
    );
    h.push_str(
        "<table class=\"data\" id=\"table-flights\"><thead><tr><th class=\"text\">flight</th>\
         <th class=\"text\">status</th><th>samples</th><th>duration [s]</th><th>inputs</th>\
         <th class=\"text\">paper V: bound</th><th class=\"text\">paper V: V̇ ≤ −rate·V</th>\
         <th class=\"text\">certificate: bound</th><th class=\"text\">certificate: V̇ ≤ −rate·V</th>\
         <th class=\"text\">files</th></tr></thead><tbody>\n",
    );
    for f in &res.flights {
        let s = &f.series;
        let p = verdict::check(s, columns::V_PAPER);
        let c = verdict::check(s, columns::V_CERT);
        let dur = s
            .col(columns::TIME)
            .and_then(|t| Some(t.last()? - t.first()?))
            .map(|d| format!("{d:.3}"))
            .unwrap_or_default();
        let claim = |which| match summary_verdict(f.summary.as_ref(), which) {
            Some(true) => " [summary: held]",
            Some(false) => " [summary: not held]",
            None => "",
        };
        let mut files = format!("<a href=\"{}\">csv</a>", esc(&rel(res, &f.csv_path)));
        if let Some(j) = &f.json_path {
            let _ = write!(files, " · <a href=\"{}\">json</a>", esc(&rel(res, j)));
        }
        let _ = writeln!(
            h,
            "<tr><td class=\"text\"><a href=\"#flight-{}\">{}</a></td><td class=\"text\">{}</td>\
             <td>{}</td><td>{dur}</td><td>{}</td><td class=\"text\">{}{}</td><td class=\"text\">{}</td>\
             <td class=\"text\">{}{}</td><td class=\"text\">{}</td><td class=\"text\">{files}</td></tr>",
            figure::sanitize(&f.name),
            esc(&f.name),
            esc(&status_of(f.summary.as_ref())),
            s.len(),
            s.input_count(),
            verdict_html(p.as_ref()),
            claim("paper"),
            rate_html(p.as_ref()),
            verdict_html(c.as_ref()),
            claim("certificate"),
            rate_html(c.as_ref()),
        );
    }
    h.push_str("</tbody></table>\n");
}

/// Flattens the scalar leaves of a JSON value into `a.b.c = text` pairs.
/// Arrays of at most 12 scalars are shown inline; longer arrays and arrays
/// of objects are summarised by their length.
pub fn flatten(v: &Value) -> Vec<(String, String)> {
    fn scalar(v: &Value) -> Option<String> {
        match v {
            Value::Null => Some("null".into()),
            Value::Bool(b) => Some(b.to_string()),
            Value::Number(n) => Some(match n.as_f64() {
                Some(x) if n.is_f64() => fmt_num(x),
                _ => n.to_string(),
            }),
            Value::String(s) => Some(s.clone()),
            _ => None,
        }
    }
    fn walk(prefix: &str, v: &Value, out: &mut Vec<(String, String)>) {
        match v {
            Value::Object(m) => {
                for (k, x) in m {
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    walk(&key, x, out);
                }
            }
            Value::Array(a) => {
                let scalars: Option<Vec<String>> = a.iter().map(scalar).collect();
                match scalars {
                    Some(s) if s.len() <= 12 => {
                        out.push((prefix.to_owned(), format!("[{}]", s.join(", "))))
                    }
                    _ if a.iter().all(|x| x.is_object()) && a.len() <= 12 => {
                        for (i, x) in a.iter().enumerate() {
                            walk(&format!("{prefix}[{i}]"), x, out);
                        }
                    }
                    _ => out.push((prefix.to_owned(), format!("({} values)", a.len()))),
                }
            }
            _ => {
                if let Some(s) = scalar(v) {
                    out.push((prefix.to_owned(), s));
                }
            }
        }
    }
    let mut out = Vec::new();
    walk("", v, &mut out);
    out
}

/// Sort rank of a flattened summary key by its top-level field.
fn key_rank(key: &str) -> usize {
    const ORDER: [&str; 9] = [
        "name",
        "description",
        "version",
        "status",
        "conditions",
        "lyapunov",
        "metrics",
        "rmse",
        "peak_u",
    ];
    let top = key.split(['.', '[']).next().unwrap_or(key);
    ORDER.iter().position(|o| *o == top).unwrap_or(ORDER.len())
}

fn fmt_num(x: f64) -> String {
    if x == 0.0 || (1e-3..1e6).contains(&x.abs()) {
        let s = format!("{x:.6}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_owned()
    } else {
        // 1.2300e-4 -> 1.23e-4
        let s = format!("{x:.4e}");
        match s.split_once('e') {
            Some((m, e)) if m.contains('.') => {
                format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
            }
            _ => s,
        }
    }
}

fn conditions(h: &mut String, res: &Results) {
    h.push_str("<h2 id=\"conditions\">Conditions</h2>\n");
    let with: Vec<&FlightFiles> = res.flights.iter().filter(|f| f.summary.is_some()).collect();
    if with.is_empty() {
        h.push_str("<p class=\"na\">No JSON summaries in flights/.</p>\n");
        return;
    }
    h.push_str(
        "<p>Every field of each flight's JSON summary (vehicle, gains, drag model, \
         integration step, control mode and rate, version, metrics, …).</p>\n",
    );
    // Keys in first-seen order over all flights.
    let flat: Vec<Vec<(String, String)>> = with
        .iter()
        .map(|f| f.summary.as_ref().map(flatten).unwrap_or_default())
        .collect();
    let mut keys: Vec<&str> = Vec::new();
    for fl in &flat {
        for (k, _) in fl {
            if !keys.contains(&k.as_str()) {
                keys.push(k);
            }
        }
    }
    // The run's identity and conditions first, then verdicts and metrics,
    // then the rest (the scenario echo, unknown fields); stable within.
    keys.sort_by_key(|k| key_rank(k));
    h.push_str(
        "<table class=\"data\" id=\"table-conditions\"><thead><tr><th class=\"text\">field</th>",
    );
    for f in &with {
        let _ = write!(h, "<th class=\"text\">{}</th>", esc(&f.name));
    }
    h.push_str("</tr></thead><tbody>\n");
    for k in keys {
        let _ = write!(h, "<tr><td class=\"text\"><code>{}</code></td>", esc(k));
        for fl in &flat {
            let v = fl
                .iter()
                .find(|(kk, _)| kk == k)
                .map(|(_, v)| v.as_str())
                .unwrap_or("");
            let _ = write!(h, "<td class=\"text\">{}</td>", esc(v));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody></table>\n");
}

fn table_html(h: &mut String, id: &str, t: &Table) {
    let numeric: Vec<bool> = (0..t.header.len())
        .map(|c| {
            t.rows
                .iter()
                .filter_map(|r| r.get(c))
                .filter(|s| !s.is_empty())
                .all(|s| s.parse::<f64>().is_ok())
        })
        .collect();
    let class = |c: usize| {
        if numeric.get(c).copied().unwrap_or(false) {
            ""
        } else {
            " class=\"text\""
        }
    };
    let _ = write!(
        h,
        "<table class=\"data\" id=\"table-{}\"><thead><tr>",
        esc(id)
    );
    for (c, x) in t.header.iter().enumerate() {
        let _ = write!(h, "<th{}>{}</th>", class(c), esc(x));
    }
    h.push_str("</tr></thead><tbody>\n");
    for r in &t.rows {
        h.push_str("<tr>");
        for c in 0..t.header.len().max(r.len()) {
            let _ = write!(
                h,
                "<td{}>{}</td>",
                class(c),
                esc(r.get(c).map(String::as_str).unwrap_or(""))
            );
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody></table>\n");
}

fn named_table(h: &mut String, res: &Results, t: &NamedTable) {
    let _ = writeln!(
        h,
        "<h3 id=\"{}\">{}</h3>",
        esc(&figure::sanitize(&t.name)),
        esc(&t.name)
    );
    for n in &t.notes {
        let _ = writeln!(h, "<p>{}</p>", esc(n));
    }
    table_html(h, &figure::sanitize(&t.name), &t.table);
    let mut links = Vec::new();
    for ext in ["csv", "md"] {
        let p = res.dir.join(format!("{}.{ext}", t.name));
        if p.is_file() {
            links.push(format!(
                "<a href=\"{}\">{}.{ext}</a>",
                esc(&rel(res, &p)),
                esc(&t.name)
            ));
        }
    }
    if !links.is_empty() {
        let _ = writeln!(h, "<p class=\"meta\">Files: {}</p>", links.join(" · "));
    }
}

fn figure_html(h: &mut String, res: &Results, fig: &Figure<'_>) -> Result<(), ReportError> {
    let svg = fig.to_svg()?;
    // Drop an XML declaration, if any: it is not allowed inside HTML.
    let svg = match svg.find("<svg") {
        Some(i) => &svg[i..],
        None => svg.as_str(),
    };
    let _ = write!(
        h,
        "<figure class=\"plot\" id=\"fig-{}\">\n{}\n<figcaption>{}",
        esc(&fig.stem),
        svg,
        esc(&fig.caption)
    );
    let mut links = Vec::new();
    for ext in ["png", "svg"] {
        let p = res
            .dir
            .join(files::FIGURES_DIR)
            .join(format!("{}.{ext}", fig.stem));
        if p.is_file() {
            links.push(format!("<a href=\"{}\">{ext}</a>", esc(&rel(res, &p))));
        }
    }
    if !links.is_empty() {
        let _ = write!(h, " ({})", links.join(" · "));
    }
    h.push_str("</figcaption>\n</figure>\n");
    Ok(())
}

fn flight_section(
    h: &mut String,
    res: &Results,
    f: &FlightFiles,
    opts: &ReportOptions,
) -> Result<(), ReportError> {
    let id = figure::sanitize(&f.name);
    let _ = writeln!(h, "<h2 id=\"flight-{id}\">Flight {}</h2>", esc(&f.name));
    if let Some(d) = f
        .summary
        .as_ref()
        .and_then(|v| v.get("description"))
        .and_then(Value::as_str)
        .filter(|d| !d.is_empty())
    {
        let _ = writeln!(h, "<p>{}</p>", esc(d));
    }
    let s = &f.series;
    let p = verdict::check(s, columns::V_PAPER);
    let c = verdict::check(s, columns::V_CERT);
    let _ = writeln!(
        h,
        "<ul class=\"verdicts\"><li>Paper's V (eq. 32), bound V(0)·exp(−2 k_min t): {}; \
         V̇ ≤ −rate·V: {} ({})</li>\
         <li>Certificate V_c, bound V_c(0)·exp(−α t): {}; V̇_c ≤ −α·V_c: {} ({})</li></ul>",
        verdict_html(p.as_ref()),
        rate_html(p.as_ref()),
        window_html(p.as_ref()),
        verdict_html(c.as_ref()),
        rate_html(c.as_ref()),
        window_html(c.as_ref())
    );
    let mut links = format!(
        "<a href=\"{}\">time series (CSV)</a>",
        esc(&rel(res, &f.csv_path))
    );
    if let Some(j) = &f.json_path {
        let _ = write!(
            links,
            " · <a href=\"{}\">summary (JSON)</a>",
            esc(&rel(res, j))
        );
    }
    let _ = writeln!(h, "<p class=\"meta\">Files: {links}</p>");
    if opts.figures {
        for fig in Figure::for_flight(f, opts.max_points) {
            figure_html(h, res, &fig)?;
        }
    }
    Ok(())
}
