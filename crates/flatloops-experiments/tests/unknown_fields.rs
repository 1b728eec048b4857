//! A typo is never a silent default: a field that is not in the schema is
//! an error in every table of every file kind (scenario, comparison spec,
//! sweep spec, results line), nested and inline tables and tables in arrays
//! included. Every table of every shipped file gets a key `zz_typo` in
//! turn, and the file must then be refused.

mod common;

use common::{parse, shipped, Kind, KINDS};

/// Every table of `v` by its path of keys and array indices.
fn tables(v: &toml::Value, at: Vec<Step>, out: &mut Vec<Vec<Step>>) {
    match v {
        toml::Value::Table(t) => {
            out.push(at.clone());
            for (k, child) in t {
                let mut p = at.clone();
                p.push(Step::Key(k.clone()));
                tables(child, p, out);
            }
        }
        toml::Value::Array(a) => {
            for (i, child) in a.iter().enumerate() {
                let mut p = at.clone();
                p.push(Step::Index(i));
                tables(child, p, out);
            }
        }
        _ => {}
    }
}

#[derive(Debug, Clone)]
enum Step {
    Key(String),
    Index(usize),
}

fn at<'a>(v: &'a mut serde_json::Value, path: &[Step]) -> &'a mut serde_json::Value {
    path.iter().fold(v, |v, s| match s {
        Step::Key(k) => &mut v[k.as_str()],
        Step::Index(i) => &mut v[*i],
    })
}

/// The text with `zz_typo = 1` added to the table at `path`.
fn with_typo(kind: Kind, text: &str, path: &[Step]) -> String {
    // Through JSON, which keeps every table where it is; TOML is written
    // back from it.
    let mut v: serde_json::Value = match kind {
        Kind::Results => serde_json::from_str(text).unwrap(),
        _ => serde_json::to_value(toml::from_str::<toml::Value>(text).unwrap()).unwrap(),
    };
    at(&mut v, path)["zz_typo"] = serde_json::json!(1);
    match kind {
        Kind::Results => v.to_string(),
        _ => toml::to_string(&v).unwrap(),
    }
}

#[test]
fn a_key_added_to_any_table_of_any_shipped_file_is_refused() {
    let mut checked = 0;
    for kind in KINDS {
        for (name, text) in shipped(kind) {
            parse(kind, &text).unwrap_or_else(|e| panic!("{name} is valid: {e}"));
            let mut paths = Vec::new();
            match kind {
                // A results line's `params` and `metrics` are maps of names
                // (any name is a parameter or a metric): only its top level
                // has fields.
                Kind::Results => paths.push(Vec::new()),
                _ => tables(&toml::from_str(&text).unwrap(), Vec::new(), &mut paths),
            }
            for path in paths {
                let typo = with_typo(kind, &text, &path);
                match parse(kind, &typo) {
                    Ok(()) => panic!("{name}: a typo in the table at {path:?} was accepted"),
                    Err(e) => assert!(
                        e.contains("zz_typo") || e.contains("did not match any variant"),
                        "{name}, table {path:?}: the message does not name the field: {e}"
                    ),
                }
                checked += 1;
            }
        }
    }
    assert!(checked > 100, "only {checked} tables");
}
