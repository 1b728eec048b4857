// Edit cases kept as data: a TOML file of tables of `[[name]]` entries,
// each an edit of a base file and what its refusal must name. Read by the
// integration tests (through `common`), the unit tests in `src/` and the
// command-line tests (by path or `include!`), so that every suite reads its
// cases one way.

/// One case: the first `from` of a base file made `to`, and what the
/// refusal names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Edit {
    /// The text of the base file to replace; it must be there. Empty (no
    /// `from` in the case file): `to` is added as the last lines.
    pub from: String,
    /// What it becomes.
    pub to: String,
    /// The field the error names (`""` where the case names none).
    pub field: String,
    /// The value the error shows, where the case checks it.
    pub value: Option<String>,
    /// Texts the message must contain.
    pub says: Vec<String>,
}

const KEYS: [&str; 5] = ["from", "to", "field", "value", "says"];

impl Edit {
    /// `base` with its first `from` made `to` (with `to` as its last lines
    /// when `from` is empty); panics when `from` is not in `base` (a case
    /// that edits nothing checks nothing).
    pub fn apply(&self, base: &str) -> String {
        if self.from.is_empty() {
            return format!("{}\n{}\n", base.trim_end_matches('\n'), self.to);
        }
        assert!(base.contains(&self.from), "{:?} not found", self.from);
        base.replacen(&self.from, &self.to, 1)
    }
}

/// The cases of the table `name` in the case file `file` (its text); panics
/// when there are none or a case has a key other than `from`, `to`, `field`,
/// `value` and `says` (`to` is required).
pub fn read(file: &str, name: &str) -> Vec<Edit> {
    let doc: toml::Table = file.parse().unwrap_or_else(|e| panic!("case file: {e}"));
    let cases = doc
        .get(name)
        .and_then(toml::Value::as_array)
        .unwrap_or_else(|| panic!("no [[{name}]] cases"));
    assert!(!cases.is_empty(), "[[{name}]] is empty");
    cases
        .iter()
        .map(|c| {
            let c = c.as_table().expect("a case is a table");
            for k in c.keys() {
                assert!(KEYS.contains(&k.as_str()), "[[{name}]]: unknown key {k}");
            }
            let text = |k: &str| c.get(k).map(|v| v.as_str().expect(k).to_string());
            let required = |k: &str| text(k).unwrap_or_else(|| panic!("[[{name}]]: no {k}"));
            Edit {
                from: text("from").unwrap_or_default(),
                to: required("to"),
                field: text("field").unwrap_or_default(),
                value: text("value"),
                says: c.get("says").map_or_else(Vec::new, |v| {
                    let list = v.as_array().expect("says is a list");
                    list.iter()
                        .map(|s| s.as_str().expect("says").to_string())
                        .collect()
                }),
            }
        })
        .collect()
}

/// Runs every case of `[[name]]` in `file` on `base`: `check` gets the case
/// and `base` so edited. Returns how many cases ran.
pub fn check(file: &str, name: &str, base: &str, mut check: impl FnMut(&Edit, &str)) -> usize {
    let cases = read(file, name);
    for e in &cases {
        check(e, &e.apply(base));
    }
    cases.len()
}

/// Asserts, for every case of `[[name]]` in `file`, that `field_of` gives
/// the case's `field` for `base` so edited. Returns how many cases ran.
pub fn assert_fields(
    file: &str,
    name: &str,
    base: &str,
    field_of: impl Fn(&str) -> String,
) -> usize {
    check(file, name, base, |e, text| {
        assert_eq!(field_of(text), e.field, "{}", e.to);
    })
}
