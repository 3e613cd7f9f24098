//! Progress bars: one at a time for the stages of a long command (collect, train, eval).

/// A progress bar counting `unit`s with the elapsed time, a message and the ETA.
pub(crate) fn progress_bar(unit: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(0);
    let template = format!("{{spinner}} [{{elapsed_precise}}] {{bar:30}} {{pos}}/{{len}} {unit} {{msg}} (ETA {{eta}})");
    bar.set_style(
        indicatif::ProgressStyle::with_template(&template).unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}

/// One progress bar at a time for the stages of a long command (collect, train, eval).
#[derive(Default)]
pub(crate) struct StageBars {
    bar: std::sync::Mutex<Option<(&'static str, indicatif::ProgressBar)>>,
}

impl StageBars {
    fn show(&self, unit: &'static str, len: u64, pos: u64, msg: String) {
        let Ok(mut slot) = self.bar.lock() else { return };
        if slot.as_ref().is_none_or(|(u, _)| *u != unit) {
            if let Some((_, old)) = slot.take() {
                old.finish_and_clear();
            }
            *slot = Some((unit, progress_bar(unit)));
        }
        if let Some((_, bar)) = slot.as_ref() {
            bar.set_length(len);
            bar.set_position(pos);
            bar.set_message(msg);
        }
    }

    /// Collection: demonstrations kept of those wanted.
    pub(crate) fn collect(&self, p: &crate::collect::Progress) {
        self.show("demos", p.length, p.position, format!("· {} kept of {} attempts", p.kept, p.attempts));
    }

    /// Training: steps of the run.
    pub(crate) fn train(&self, p: &crate::policy::TrainProgress) {
        let val = p.val_loss.map(|v| format!(", val {v:.4}")).unwrap_or_default();
        self.show(
            "steps",
            p.steps as u64,
            p.step as u64,
            format!("epoch {}/{} loss {:.4}{val}", p.epoch, p.epochs, p.loss),
        );
    }

    /// Evaluation: tasks of all controllers; also a line on stderr per task when stderr is
    /// not a terminal (a bar is not drawn there).
    pub(crate) fn eval(&self, p: &crate::eval::EvalProgress<'_>) {
        if !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
            eprintln!("eval {}/{}: {}: {}", p.done + 1, p.total, p.controller, p.task);
        }
        self.show("task evaluations", p.total as u64, p.done as u64, format!("{}: {}", p.controller, p.task));
    }

    /// Brain analysis: answers asked for; also a line on stderr per answer when stderr is not a
    /// terminal (each answer of a local model takes tens of seconds).
    pub(crate) fn answers(&self, done: usize, total: usize, msg: &str) {
        if !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
            eprintln!("analyze {}/{total}: {msg}", done + 1);
        }
        self.show("answers", total as u64, done as u64, msg.to_string());
    }

    /// Clears the bar shown, if any.
    pub(crate) fn finish(&self) {
        if let Some((_, bar)) = self.bar.lock().ok().and_then(|mut s| s.take()) {
            bar.finish_and_clear();
        }
    }
}
