//! The pretrained sentence encoder: the same vectors as the reference implementation, unit
//! norm, paraphrases closer than unrelated sentences, and errors that name the file.

use std::path::PathBuf;

use bbsea::policy::SentenceEncoder;

use crate::util::repo;

/// The shipped encoder's directory: `BBSEA_TEXT_MODEL` (scripts/test.sh sets it after
/// scripts/text-model.sh installs the model), else the project venv's copy.
pub fn text_model() -> PathBuf {
    std::env::var_os("BBSEA_TEXT_MODEL")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo().join(".venv/models/all-MiniLM-L6-v2"))
}

fn encoder() -> SentenceEncoder {
    SentenceEncoder::load(&text_model()).unwrap_or_else(|e| panic!("{e} (run scripts/text-model.sh)"))
}

/// `tests/fixtures/minilm-reference.json` was computed by Hugging Face transformers (AutoModel,
/// mean pooling over the attention mask, L2 normalisation) on the same model files.
#[test]
fn the_sentence_encoder_gives_the_reference_implementations_vectors() {
    let reference: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(repo().join("tests/fixtures/minilm-reference.json")).unwrap())
            .unwrap();
    let sentences: Vec<&str> =
        reference["sentences"].as_array().unwrap().iter().map(|s| s["text"].as_str().unwrap()).collect();
    let enc = encoder();
    assert_eq!(enc.dim(), 384);
    assert!(enc.weight_bytes() > 80_000_000, "{}", enc.weight_bytes());
    let e = enc.embed(&sentences).unwrap();
    assert_eq!(e.size(), [5, 384]);
    let rows: Vec<Vec<f32>> = (0..5).map(|i| Vec::try_from(e.get(i)).unwrap()).collect();
    for (i, s) in reference["sentences"].as_array().unwrap().iter().enumerate() {
        let norm: f32 = rows[i].iter().map(|x| x * x).sum::<f32>().sqrt();
        assert!((norm - 1.0).abs() < 1e-5, "unit norm: {norm}");
        for (k, want) in s["first8"].as_array().unwrap().iter().enumerate() {
            let want = want.as_f64().unwrap() as f32;
            assert!((rows[i][k] - want).abs() < 1e-4, "'{}' [{k}]: {} vs {want}", sentences[i], rows[i][k]);
        }
        let sum: f32 = rows[i].iter().sum();
        assert!((sum - s["sum"].as_f64().unwrap() as f32).abs() < 1e-3, "'{}': sum {sum}", sentences[i]);
    }
    let cos = |a: usize, b: usize| rows[a].iter().zip(&rows[b]).map(|(x, y)| x * y).sum::<f32>();
    for (a, row) in reference["cosine"].as_array().unwrap().iter().enumerate() {
        for (b, want) in row.as_array().unwrap().iter().enumerate() {
            assert!((cos(a, b) - want.as_f64().unwrap() as f32).abs() < 1e-4, "cos({a}, {b})");
        }
    }
    // "push the bowl towards the rear" is nearer its paraphrase than any other sentence.
    assert!(cos(0, 1) > 0.8 && [2, 3, 4].iter().all(|&k| cos(0, k) < 0.3), "{}", cos(0, 1));
    // Batching pads; a sentence alone gets the vector it gets in the batch.
    let alone: Vec<f32> = Vec::try_from(enc.embed(&[sentences[2]]).unwrap().get(0)).unwrap();
    assert!(alone.iter().zip(&rows[2]).all(|(a, b)| (a - b).abs() < 1e-5));
}

#[test]
fn a_missing_or_broken_model_is_an_error_naming_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let err = SentenceEncoder::load(tmp.path()).unwrap_err().to_string();
    assert!(err.contains("config.json") && err.contains("scripts/text-model.sh"), "{err}");
    let src = text_model();
    for f in ["config.json", "tokenizer.json"] {
        std::fs::copy(src.join(f), tmp.path().join(f)).unwrap();
    }
    std::fs::write(tmp.path().join("model.safetensors"), b"not safetensors").unwrap();
    let err = SentenceEncoder::load(tmp.path()).unwrap_err().to_string();
    assert!(err.contains("model.safetensors"), "{err}");
    // A config that does not fit the weights names the first tensor that differs.
    std::fs::copy(src.join("model.safetensors"), tmp.path().join("model.safetensors")).unwrap();
    let cfg = std::fs::read_to_string(src.join("config.json")).unwrap().replace("1536", "1024");
    std::fs::write(tmp.path().join("config.json"), cfg).unwrap();
    let err = SentenceEncoder::load(tmp.path()).unwrap_err().to_string();
    assert!(err.contains("model.safetensors") && err.contains("intermediate.dense"), "{err}");
    std::fs::write(tmp.path().join("tokenizer.json"), b"{").unwrap();
    let err = SentenceEncoder::load(tmp.path()).unwrap_err().to_string();
    assert!(err.contains("tokenizer.json"), "{err}");
}

/// The diversity analysis on the sentence encoder's vectors: a paraphrase is nearer its task
/// than an unrelated task is, and the method is named.
#[test]
fn diversity_on_sentence_vectors_sees_meaning() {
    use bbsea::eval::{SENTENCE_METHOD, TaskText, diversity_of, sentence_vectors};
    let task = |t: &str| TaskText { task: t.into(), scene: "s".into(), source: "f".into() };
    let tasks =
        vec![task("close the drawer"), task("shut the drawer"), task("launch the green block using the catapult")];
    let vecs = sentence_vectors(&tasks, &encoder()).unwrap();
    let d = diversity_of(tasks, vecs, SENTENCE_METHOD, 2, 0).unwrap();
    assert_eq!(d.method, SENTENCE_METHOD);
    assert!(d.distances[0][1] < 0.5 * d.distances[0][2], "{:?}", d.distances);
    assert_eq!(d.clusters[0], d.clusters[1]);
    assert_ne!(d.clusters[0], d.clusters[2]);
}
