//! Networks: the Transformer encoder with RoPE attention and causal bands, the Gaussian policy,
//! the critics, seeded initialisation and parameters by name.

pub mod attention;
pub mod critic;
pub mod encoder;
pub mod head;
pub mod init;
pub mod mask;
pub mod params;
pub mod policy;

pub use attention::{RopeAttention, RopeAttentionConfig};
pub use critic::{Critic, CriticConfig};
pub use encoder::{EncoderBlock, EncoderConfig, SequenceEncoder, StepCache};
pub use head::{MlpHead, MlpHeadConfig};
pub use mask::{band_mask, layer_bands, receptive_field, MaskCache};
pub use params::{collect_grads, collect_params, load_params, NamedTensor};
pub use policy::{PolicyNet, PolicyNetConfig};
