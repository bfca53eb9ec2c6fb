//! ECoT's embodied chain of thought (MichalZawalski/embodied-CoT): the chain as a type, the
//! training-format writer, a parser that also reads what the released checkpoint emits, the
//! movement primitives and their labelling rule, the prompt templates, and the subsets of tags
//! a shorter chain keeps.

pub mod chain;
pub mod format;
pub mod parse;
pub mod primitives;
pub mod prompt;
pub mod subset;

pub use chain::{NamedBox, Reasoning, Tag, CHAIN_SIDE};
pub use format::format_chain;
pub use parse::{parse_chain, Parsed};
pub use primitives::{classify_movement, label_primitives, Primitive};
pub use subset::ChainTags;
