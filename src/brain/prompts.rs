//! The paper's three base prompts (appendix E, verbatim in `prompts/`) and the prompt
//! construction of its listing "Prompt construction", exactly; and their JSON versions
//! (`prompts/json/`: the same content, the examples' answers written as JSON objects, and an
//! instruction to answer with one), whose construction ends in `answer:` instead. A fourth,
//! bbsea's own, asks for rewordings of a task (`task_paraphrase.txt`, instruction
//! augmentation), built the same way.

use std::path::Path;

use super::BrainError;
use super::llm::LlmFormat;

/// The three base prompts.
#[derive(Clone, Debug, PartialEq)]
pub struct Prompts {
    /// Task proposal.
    pub proposal: String,
    /// Task decomposition.
    pub decomposition: String,
    /// Success inference.
    pub inference: String,
    /// Rewordings of a task (not the paper's: bbsea's instruction augmentation).
    pub paraphrase: String,
    /// What the prompts ask the model to write.
    pub format: LlmFormat,
}

/// File names of the base prompts inside a prompts directory.
pub const PROMPT_FILES: [&str; 3] = ["task_proposal.txt", "task_decomposition.txt", "success_inference.txt"];
/// File name of the rewording prompt inside a prompts directory (optional there: the built-in
/// one is used when the directory has none).
pub const PARAPHRASE_FILE: &str = "task_paraphrase.txt";

/// A base prompt as the construction expects it: the file without its final newline.
fn base(text: &str) -> String {
    text.trim_end_matches(['\n', '\r']).to_string()
}

impl Default for Prompts {
    fn default() -> Self {
        Prompts {
            proposal: base(include_str!("../../prompts/task_proposal.txt")),
            decomposition: base(include_str!("../../prompts/task_decomposition.txt")),
            inference: base(include_str!("../../prompts/success_inference.txt")),
            paraphrase: base(include_str!("../../prompts/task_paraphrase.txt")),
            format: LlmFormat::Text,
        }
    }
}

impl Prompts {
    /// The built-in prompts of a format.
    pub fn builtin(format: LlmFormat) -> Prompts {
        match format {
            LlmFormat::Text => Prompts::default(),
            LlmFormat::Json => Prompts {
                proposal: base(include_str!("../../prompts/json/task_proposal.txt")),
                decomposition: base(include_str!("../../prompts/json/task_decomposition.txt")),
                inference: base(include_str!("../../prompts/json/success_inference.txt")),
                paraphrase: base(include_str!("../../prompts/json/task_paraphrase.txt")),
                format,
            },
        }
    }

    /// Reads the three files from `dir` (all three must be there), prompts of `format`, and
    /// [`PARAPHRASE_FILE`] when it is there (else the built-in one of `format`).
    pub fn from_dir(dir: &Path, format: LlmFormat) -> Result<Prompts, BrainError> {
        let read = |f: &str| {
            let p = dir.join(f);
            std::fs::read_to_string(&p)
                .map(|t| base(&t))
                .map_err(|e| BrainError::Prompts { path: p, message: e.to_string() })
        };
        Ok(Prompts {
            proposal: read(PROMPT_FILES[0])?,
            decomposition: read(PROMPT_FILES[1])?,
            inference: read(PROMPT_FILES[2])?,
            paraphrase: match dir.join(PARAPHRASE_FILE).exists() {
                true => read(PARAPHRASE_FILE)?,
                false => Prompts::builtin(format).paraphrase,
            },
            format,
        })
    }

    /// Where the text construction asks the model to start, or `answer:` for JSON.
    fn tail(&self, text: &'static str) -> &'static str {
        match self.format {
            LlmFormat::Text => text,
            LlmFormat::Json => "answer:",
        }
    }

    /// `base + '\n' + '```' + '\n' + 'scene graph:' + '\n' + graph + 'tasks:'`
    pub fn proposal_prompt(&self, graph_text: &str) -> String {
        format!("{}\n```\nscene graph:\n{}{}", self.proposal, graph_text, self.tail("tasks:"))
    }

    /// `base + '\n' + '```' + '\n' + 'task description: ' + task + '\n' + 'scene graph:' + '\n' + graph + 'reasoning: '`
    pub fn decomposition_prompt(&self, task: &str, graph_text: &str) -> String {
        let tail = self.tail("reasoning: ");
        format!("{}\n```\ntask description: {}\nscene graph:\n{}{tail}", self.decomposition, task, graph_text)
    }

    /// `base + '\n' + '```' + '\n' + 'task description: ' + task + '\n' + 'scene graph list:' + '\n' + list + 'success metric: '`,
    /// each graph of the list preceded by `  ----------` as in the base prompt's examples.
    pub fn inference_prompt(&self, task: &str, graph_texts: &[String]) -> String {
        let list: String = graph_texts.iter().map(|g| format!("  ----------\n{g}")).collect();
        let tail = self.tail("success metric: ");
        format!("{}\n```\ntask description: {}\nscene graph list:\n{}{tail}", self.inference, task, list)
    }

    /// `base + '\n' + '```' + '\n' + 'task description: ' + task + '\n' + 'number of rewordings: ' +
    /// k + '\n' + 'rewordings:'`. The scene's other objects are not listed: given them, the small
    /// model rewrote a task about one object as tasks about the others ([`crate::brain::paraphrase`]).
    pub fn paraphrase_prompt(&self, task: &str, k: usize) -> String {
        let tail = self.tail("rewordings:");
        format!("{}\n```\ntask description: {task}\nnumber of rewordings: {k}\n{tail}", self.paraphrase)
    }
}
