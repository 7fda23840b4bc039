//! DETR's `MLP`: linear layers named `layers.{i}` with ReLU between them.
use tch::{nn, nn::Module, Tensor};

#[derive(Debug)]
pub struct Mlp {
    layers: Vec<nn::Linear>,
}

impl Mlp {
    /// `dims` = [input, hidden…, output]; one linear layer per consecutive pair.
    pub fn new(vs: nn::Path, dims: &[i64]) -> Self {
        let layers = dims
            .windows(2)
            .enumerate()
            .map(|(i, pair)| nn::linear(&vs / "layers" / i, pair[0], pair[1], Default::default()))
            .collect();
        Self { layers }
    }

    /// The last layer, which callers re-initialize (e.g. zero offsets at the start).
    pub fn last_layer(&self) -> &nn::Linear {
        self.layers.last().expect("an MLP has at least one layer")
    }
}

impl Module for Mlp {
    fn forward(&self, xs: &Tensor) -> Tensor {
        let last = self.layers.len() - 1;
        self.layers
            .iter()
            .enumerate()
            .fold(xs.shallow_clone(), |x, (i, layer)| {
                let y = x.apply(layer);
                if i < last {
                    y.relu()
                } else {
                    y
                }
            })
    }
}
