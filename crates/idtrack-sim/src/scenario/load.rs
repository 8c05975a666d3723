//! Loading a scenario: the built-in ones, files and TOML text, and errors that name the file, the
//! line and the field.

use super::Scenario;
use std::path::Path;

/// A scenario file could not be used. The message names the file, the line and the field.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    pub file: String,
    /// 1-based line (0 when unknown).
    pub line: usize,
    /// 1-based column (0 when unknown).
    pub column: usize,
    /// Dotted path of the field, e.g. `person[2].speed`.
    pub field: String,
    pub message: String,
}

impl std::fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.file)?;
        if self.line > 0 {
            write!(f, ":{}:{}", self.line, self.column)?;
        }
        if !self.field.is_empty() {
            write!(f, ": field `{}`", self.field)?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for ScenarioError {}

const BUILTIN: [(&str, &str); 8] = [
    ("exp1", include_str!("../../scenarios/exp1.toml")),
    ("exp2", include_str!("../../scenarios/exp2.toml")),
    ("exp3", include_str!("../../scenarios/exp3.toml")),
    ("exp4", include_str!("../../scenarios/exp4.toml")),
    ("exp5", include_str!("../../scenarios/exp5.toml")),
    (
        "exp5_crossing",
        include_str!("../../scenarios/exp5_crossing.toml"),
    ),
    (
        "exp5_target_leaves",
        include_str!("../../scenarios/exp5_target_leaves.toml"),
    ),
    (
        "office_patrol",
        include_str!("../../scenarios/office_patrol.toml"),
    ),
];

impl Scenario {
    /// Names of the scenarios shipped with the crate.
    pub fn builtin_names() -> Vec<&'static str> {
        BUILTIN.iter().map(|(n, _)| *n).collect()
    }

    /// A shipped scenario (`exp1` .. `exp5`), embedded in the binary so it works from any directory.
    pub fn builtin(name: &str) -> Result<Scenario, ScenarioError> {
        match BUILTIN.iter().find(|(n, _)| *n == name) {
            Some((n, text)) => Scenario::from_toml_str(text, &format!("builtin:{n}.toml")),
            None => Err(ScenarioError {
                file: name.into(),
                line: 0,
                column: 0,
                field: "scenario".into(),
                message: format!(
                    "no built-in scenario of that name (have: {})",
                    Scenario::builtin_names().join(", ")
                ),
            }),
        }
    }

    /// A built-in name or a path to a TOML file.
    pub fn load(name_or_path: &str) -> Result<Scenario, ScenarioError> {
        if BUILTIN.iter().any(|(n, _)| *n == name_or_path) {
            Scenario::builtin(name_or_path)
        } else {
            Scenario::from_file(Path::new(name_or_path))
        }
    }

    pub fn from_file(path: &Path) -> Result<Scenario, ScenarioError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
            file: file.clone(),
            line: 0,
            column: 0,
            field: String::new(),
            message: format!("cannot read the scenario file: {e}"),
        })?;
        Scenario::from_toml_str(&text, &file)
    }

    /// Parse and check a scenario. `file` is only used in error messages.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Scenario, ScenarioError> {
        let sc: Scenario = toml::from_str(text).map_err(|e| {
            let (line, column, field) = match e.span() {
                Some(span) => locate(text, span.start),
                None => (0, 0, String::new()),
            };
            let message = e.message().trim().to_string();
            // `unknown field `x``/`missing field `x`` name the field themselves; append it to the path.
            let field = match backticked(&message) {
                Some(f)
                    if message.starts_with("unknown field")
                        || message.starts_with("missing field") =>
                {
                    if field.is_empty() || field.ends_with(&f) {
                        join_field(&table_path_at(text, span_start(&e)), &f)
                    } else {
                        field
                    }
                }
                _ => field,
            };
            ScenarioError {
                file: file.into(),
                line,
                column,
                field: if field.is_empty() {
                    "(document)".into()
                } else {
                    field
                },
                message,
            }
        })?;
        sc.validate(text, file)?;
        Ok(sc)
    }
}

fn span_start(e: &toml::de::Error) -> usize {
    e.span().map(|s| s.start).unwrap_or(0)
}

fn backticked(msg: &str) -> Option<String> {
    let a = msg.find('`')?;
    let b = msg[a + 1..].find('`')?;
    Some(msg[a + 1..a + 1 + b].to_string())
}

fn join_field(table: &str, key: &str) -> String {
    if table.is_empty() {
        key.to_string()
    } else {
        format!("{table}.{key}")
    }
}

/// Line, column and dotted field path of a byte offset in a TOML document.
fn locate(text: &str, offset: usize) -> (usize, usize, String) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map(|i| i + 1).unwrap_or(0);
    let column = before[line_start..].chars().count() + 1;
    let line_text = text[line_start..].lines().next().unwrap_or("");
    let table = table_path_at(text, offset);
    let key = line_text
        .split_once('=')
        .map(|(k, _)| k.trim().trim_matches('"').to_string())
        .filter(|k| !k.is_empty() && !k.starts_with('['));
    let field = match key {
        Some(k) => join_field(&table, &k),
        None => table,
    };
    (line, column, field)
}

/// The table header in force at `offset`, with array-of-tables indices: `person[1]`.
pub(super) fn table_path_at(text: &str, offset: usize) -> String {
    let mut counts: std::collections::HashMap<String, usize> = Default::default();
    let mut current = String::new();
    let mut pos = 0usize;
    for line in text.split_inclusive('\n') {
        if pos > offset {
            break;
        }
        let t = line.trim();
        if let Some(name) = t.strip_prefix("[[").and_then(|r| r.split("]]").next()) {
            let name = name.trim().to_string();
            let n = counts.entry(name.clone()).or_insert(0);
            current = format!("{name}[{n}]");
            *n += 1;
        } else if let Some(name) = t.strip_prefix('[').and_then(|r| r.split(']').next()) {
            current = name.trim().to_string();
        }
        pos += line.len();
    }
    current
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_parse() {
        for n in Scenario::builtin_names() {
            let s = Scenario::builtin(n).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(s.name, n);
            assert!(s.people.len() >= 3, "{n}");
        }
    }

    #[test]
    fn unknown_field_names_file_line_field() {
        let text = "name = \"x\"\n[[person]]\nname = \"obama\"\n\n[[person]]\nname = \"biden\"\nspead = 1.0\n";
        let e = Scenario::from_toml_str(text, "bad.toml").unwrap_err();
        assert_eq!(e.file, "bad.toml");
        assert_eq!(e.line, 7, "{e}");
        assert_eq!(e.field, "person[1].spead", "{e}");
        let s = e.to_string();
        assert!(s.starts_with("bad.toml:7:") && s.contains("spead"), "{s}");
    }

    #[test]
    fn wrong_type_names_field() {
        let text = "name = \"x\"\n[laser]\nrate_hz = \"fast\"\n";
        let e = Scenario::from_toml_str(text, "t.toml").unwrap_err();
        assert_eq!((e.line, e.field.as_str()), (3, "laser.rate_hz"), "{e}");
    }

    #[test]
    fn bad_value_names_field() {
        let text = "name = \"x\"\n[[person]]\nname = \"a\"\n[[person]]\nname = \"b\"\nspeed = -1\n";
        let e = Scenario::from_toml_str(text, "v.toml").unwrap_err();
        assert_eq!((e.line, e.field.as_str()), (6, "person[1].speed"), "{e}");
        let text = "name = \"x\"\ntarget = \"nobody\"\n[[person]]\nname = \"a\"\n";
        let e = Scenario::from_toml_str(text, "v.toml").unwrap_err();
        assert_eq!((e.line, e.field.as_str()), (2, "target"), "{e}");
    }

    #[test]
    fn syntax_error_has_line() {
        let text = "name = \"x\"\n[room]\nwidth = = 3\n";
        let e = Scenario::from_toml_str(text, "s.toml").unwrap_err();
        assert_eq!(e.line, 3, "{e}");
    }

    #[test]
    fn missing_file_named() {
        let e = Scenario::from_file(Path::new("/nonexistent/x.toml")).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/x.toml"));
    }
}
