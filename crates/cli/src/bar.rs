//! Progress bars: indicatif drawing what a lab stage reports through `safeswim_lab::progress`.

use indicatif::{ProgressBar, ProgressStyle};
use safeswim_lab::progress::Progress;

/// A terminal progress bar, or a hidden one (`--no-progress`, `--quiet`).
pub struct Bar(ProgressBar);

impl Bar {
    /// A bar drawn with `template` (indicatif's syntax), hidden when `show` is false.
    pub fn new(show: bool, template: &str) -> Self {
        let bar = if show { ProgressBar::new(0) } else { ProgressBar::hidden() };
        bar.set_style(ProgressStyle::with_template(template).expect("valid template"));
        Bar(bar)
    }

    /// Removes the bar from the terminal.
    pub fn clear(&self) {
        self.0.finish_and_clear();
    }
}

impl Progress for Bar {
    fn start(&self, len: u64) {
        self.0.reset();
        self.0.set_length(len);
    }
    fn set_length(&self, len: u64) {
        self.0.set_length(len);
    }
    fn advance(&self, n: u64) {
        self.0.inc(n);
    }
    fn set_position(&self, pos: u64) {
        self.0.set_position(pos);
    }
    fn message(&self, msg: &str) {
        self.0.set_message(msg.to_string());
    }
    fn finish(&self) {
        self.0.finish_and_clear();
    }
}

/// The bar of a sweep's training: episodes trained over all its runs.
pub const SWEEP_EPISODES: &str = "[{elapsed_precise}] {bar:40} {pos}/{len} {msg} (eta {eta})";
