//! Learned grounding of a task's words in the sensed objects ([`TextEncoderKind::MinilmTokens`]):
//! each scene slot attends over the task's word pieces (frozen MiniLM states, in context) to
//! find the words that name its object, and scores every sensed object by how close its name's
//! states are to those words in the encoder's own space, plus learned terms on the words and on
//! the object's box. Nothing is matched as strings: "cube" finds the block because the
//! pretrained encoder puts them near each other, and which words a slot reads ("the one after
//! 'into'") is learned from the demonstrations.
//!
//! [`TextEncoderKind::MinilmTokens`]: super::text::TextEncoderKind::MinilmTokens

use tch::nn::{self, Module};
use tch::{Kind, Tensor};

use super::config::OBJECT_GEOMETRY;
use super::text::MINILM_DIM;

/// Width of the learned query and key spaces.
const KEY: i64 = 32;
/// The starting weight of the pretrained similarity between a slot's words and a name.
const SIMILARITY_SCALE: f64 = 10.0;

/// A slot's scores of the objects from the task's word pieces, the objects' names and boxes.
#[derive(Debug)]
pub struct TokenGrounding {
    slots: i64,
    /// Task vector → per slot, a query over the pieces.
    piece_query: nn::Linear,
    /// Piece state → key of that query.
    piece_key: nn::Linear,
    /// Piece state → per slot, a bias of reading it (what kind of word a slot wants).
    piece_bias: nn::Linear,
    /// The weight of the pretrained similarity (learned, one per slot).
    similarity: Tensor,
    /// Read words → learned query over names.
    name_query: nn::Linear,
    /// Name state → its key.
    name_key: nn::Linear,
    /// Task vector → per slot, a query over the boxes.
    box_query: nn::Linear,
    /// Box (centre and size) → its key.
    box_key: nn::Linear,
    /// Task vector → per slot, the score of attending nothing.
    nothing: nn::Linear,
}

impl TokenGrounding {
    /// Fresh weights under `p` for `slots` slots and task vectors of `text_dim`.
    pub fn new(p: nn::Path, slots: i64, text_dim: i64) -> TokenGrounding {
        let lin = |name: &str, i: i64, o: i64| nn::linear(&p / name, i, o, Default::default());
        TokenGrounding {
            slots,
            piece_query: lin("piece_query", text_dim, slots * KEY),
            piece_key: lin("piece_key", MINILM_DIM, KEY),
            piece_bias: lin("piece_bias", MINILM_DIM, slots),
            similarity: p.var("similarity", &[1, slots, 1], nn::Init::Const(SIMILARITY_SCALE)),
            name_query: lin("name_query", MINILM_DIM, KEY),
            name_key: lin("name_key", MINILM_DIM, KEY),
            box_query: lin("box_query", text_dim, slots * KEY),
            box_key: lin("box_key", OBJECT_GEOMETRY as i64, KEY),
            nothing: lin("nothing", text_dim, slots),
        }
    }

    /// Scores for tasks `task` [B, text_dim] with word pieces `pieces` [B, T, 384] (unit rows)
    /// and `mask` [B, T], over objects whose names' mean pieces are `names` [B, N, 384] (unit
    /// rows) and whose boxes are `geometry` [B, N, 6] (`None`: no object): [B, slots, 1 +
    /// objects], "nothing" first.
    pub fn scores(&self, task: &Tensor, pieces: &Tensor, mask: &Tensor, objects: Option<(&Tensor, &Tensor)>) -> Tensor {
        let b = task.size()[0];
        let scale = (KEY as f64).sqrt();
        let q = task.apply(&self.piece_query).view([b, self.slots, KEY]);
        let k = pieces.apply(&self.piece_key);
        let bias = pieces.apply(&self.piece_bias).transpose(1, 2);
        let read_logits = (q.matmul(&k.transpose(1, 2)) / scale + bias).masked_fill(&mask.unsqueeze(1).eq(0.0), -1e9);
        let read = read_logits.softmax(-1, Kind::Float);
        let words = read.matmul(pieces);
        let nothing = task.apply(&self.nothing).unsqueeze(-1);
        match objects {
            None => nothing,
            Some((names, geometry)) => {
                let norm = words.norm_scalaropt_dim(2.0, [2i64].as_slice(), true).clamp_min(1e-6);
                let similar = (&words / norm).matmul(&names.transpose(1, 2)) * &self.similarity;
                let learned =
                    words.apply(&self.name_query).matmul(&names.apply(&self.name_key).transpose(1, 2)) / scale;
                let bq = task.apply(&self.box_query).view([b, self.slots, KEY]);
                let boxes = bq.matmul(&self.box_key.forward(geometry).transpose(1, 2)) / scale;
                Tensor::cat(&[nothing, similar + learned + boxes], 2)
            }
        }
    }
}
