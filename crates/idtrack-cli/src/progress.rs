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
