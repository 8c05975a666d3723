//! Progress bars for long commands: drawn on a terminal only, never when stderr is piped or under
//! CI (`CI=true`), so logs stay free of control characters.
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;

/// A bar of `len` steps of `unit` with `message` in front, or a hidden one when `quiet`, when
/// stderr is not a terminal or under CI.
pub fn bar(len: u64, unit: &str, message: String, quiet: bool) -> ProgressBar {
    let ci = std::env::var("CI").is_ok_and(|v| v == "true");
    if quiet || ci || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let b = ProgressBar::new(len);
    b.set_style(
        ProgressStyle::with_template(&format!(
            "{{spinner}} {{msg}} [{{bar:40}}] {{pos}}/{{len}} {unit} {{elapsed}} eta {{eta}}"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    b.set_message(message);
    b
}

/// A bar of `len` steps, each finished step reported with a line of text: on a terminal the line
/// is printed above the bar and the bar moves on; piped or under CI only the lines are printed
/// (as they always were), so logs read the same.
pub struct LineBar(ProgressBar);

impl LineBar {
    pub fn new(len: u64, unit: &str, message: String) -> Self {
        LineBar(bar(len, unit, message, false))
    }
    /// One step done, with its line.
    pub fn step(&self, line: &str) {
        if self.0.is_hidden() {
            eprintln!("{line}");
        } else {
            self.0.println(line);
            self.0.inc(1);
        }
    }
    pub fn finish(&self) {
        self.0.finish_and_clear();
    }
}
