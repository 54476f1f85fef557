//! Progress of long work on standard error: bars with the time left, drawn only
//! when standard error is a terminal. Piped or redirected (CI logs, `2>file`) they
//! draw nothing, so output stays the same run to run.
//!
//! Every bar of the process shares one [`MultiProgress`], so bars made at once (one
//! per parallel bake, a clip's frames inside a bake) stack instead of drawing over
//! each other.

use std::io::IsTerminal;
use std::sync::OnceLock;

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

/// The bars of this process, or `None` when standard error is not a terminal.
fn terminal() -> Option<&'static MultiProgress> {
    static BARS: OnceLock<Option<MultiProgress>> = OnceLock::new();
    BARS.get_or_init(|| {
        std::io::stderr().is_terminal().then(|| MultiProgress::with_draw_target(ProgressDrawTarget::stderr()))
    })
    .as_ref()
}

/// One bar; every method does nothing when it is not drawn. It may be shared by
/// threads (`inc` from a parallel loop). Dropping it clears it, so a message or an
/// error printed next is not drawn over.
pub struct Bar(Option<ProgressBar>);

impl Bar {
    /// A bar of `steps` steps named `name`, below the others (none for 0 steps).
    pub fn new(name: &str, steps: u64) -> Bar {
        Bar::on(terminal().filter(|_| steps > 0), name, steps)
    }

    fn on(bars: Option<&MultiProgress>, name: &str, steps: u64) -> Bar {
        Bar(bars.map(|m| {
            let bar = m.add(ProgressBar::new(steps));
            bar.set_style(
                ProgressStyle::with_template("{prefix:>24} [{bar:30}] {pos}/{len} {msg} ({elapsed}, {eta} left)")
                    .expect("template")
                    .progress_chars("=> "),
            );
            bar.set_prefix(name.to_string());
            bar
        }))
    }

    /// One more step done.
    pub fn inc(&self) {
        self.inc_by(1);
    }

    /// `n` more steps done.
    pub fn inc_by(&self, n: u64) {
        if let Some(b) = &self.0 {
            b.inc(n);
        }
    }

    /// One more step done, and what comes next.
    pub fn next(&self, what: &str) {
        if let Some(b) = &self.0 {
            b.inc(1);
            b.set_message(what.to_string());
        }
    }
}

impl Drop for Bar {
    fn drop(&mut self) {
        if let Some(b) = &self.0 {
            b.finish_and_clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bars_are_drawn_only_on_a_terminal() {
        assert_eq!(Bar::new("test", 3).0.is_some(), std::io::stderr().is_terminal());
        assert!(Bar::new("nothing to do", 0).0.is_none());
    }

    #[test]
    fn a_bar_counts_its_steps_from_threads() {
        let hidden = MultiProgress::with_draw_target(ProgressDrawTarget::hidden());
        let bar = Bar::on(Some(&hidden), "test", 100);
        bar.next("first");
        std::thread::scope(|s| {
            for _ in 0..4 {
                s.spawn(|| (0..10).for_each(|_| bar.inc()));
            }
        });
        bar.inc_by(5);
        assert_eq!(bar.0.as_ref().map(|b| b.position()), Some(46));
    }
}
