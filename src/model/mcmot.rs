//! The MCMOT model (thesis §5.3, docs/design.md §7): one forward pass per timestep over all cameras,
//! shared by training, offline tracking and the service.
mod bev_path;
mod global_path;

use super::appearance_head::AppearanceHead;
use super::association_maps::AssociationMaps;
use super::backbone::{feature_size, Backbone};
use super::bev::{BevGrid, BevSamplingGrid};
use super::colour_lift::colour_grid;
use super::config::{Architecture, ModelConfig};
use super::cylinder_codec::CylinderCodec;
use super::dense_head::{DenseMaps, Proposals};
use super::heads::{Heads, LayerOutput};
use super::memory_format;
use super::position::sine2d;
use super::queries::TrackQueries;
use super::scene::{SceneCache, SceneGeometry};
use anyhow::bail;
use bev_path::BevModules;
use global_path::GlobalModules;
use tch::{nn, Device, Kind, Tensor};

/// Everything one step produces.
#[derive(Debug)]
pub struct ModelOutput {
    /// Per decoder layer (aux outputs first, the final layer last), rows = [tracks; objects].
    pub layers: Vec<LayerOutput>,
    /// [Q, d] final-layer embeddings: the next step's track queries for kept tracks.
    pub embeddings: Tensor,
    pub num_track_queries: i64,
    /// `bev` only: the dense maps for the heatmap losses.
    pub dense: Option<DenseMaps>,
    /// `bev` only: the heatmap peaks that became the object queries (their references).
    pub proposals: Option<Proposals>,
    /// `bev` models with association heads: motion, embeddings and the motion features.
    pub association: Option<AssociationMaps>,
}

impl ModelOutput {
    pub fn last(&self) -> &LayerOutput {
        self.layers
            .last()
            .expect("a model has at least one decoder layer")
    }
}

/// One session's timestep in a (possibly batched) forward.
pub struct StepInput<'a> {
    /// [V, 3, H, W] RGB in [0, 1] at the model's image size, cameras in the cache's order.
    pub images: &'a Tensor,
    pub cache: &'a SceneCache,
    pub tracks: &'a TrackQueries,
    /// Run the decoder. Without it the output has the dense maps and proposals only: all
    /// that SORT on the heatmap's peaks reads (`bev` models; `global` ones always decode).
    pub decode: bool,
    /// The motion features of the session's previous step (`AssociationMaps`), `gap` steps
    /// before this one; without them the motion head compares the step with itself.
    pub previous: Option<&'a Tensor>,
    pub gap: f64,
    /// Run the association heads (and the colour lift they read); a tracker that reads
    /// neither motion nor embeddings skips them.
    pub associate: bool,
}

#[derive(Debug)]
enum Modules {
    Global(Box<GlobalModules>),
    Bev(Box<BevModules>),
}

#[derive(Debug)]
pub struct Mcmot {
    config: ModelConfig,
    vs: nn::VarStore,
    /// Weights and input images channels-last (see `use_channels_last`).
    channels_last: bool,
    /// What the backbone, BEV encoder and dense head compute in (`prepare_for_inference`).
    compute_kind: Kind,
    backbone: Backbone,
    modules: Modules,
    heads: Heads,
    appearance: Option<AppearanceHead>,
}

impl Mcmot {
    /// A randomly initialized model (seed with `tch::manual_seed` first for reproducibility).
    pub fn new(config: ModelConfig, device: Device) -> anyhow::Result<Self> {
        config.validate()?;
        let vs = nn::VarStore::new(device);
        let root = vs.root();
        let d = config.d_model;
        let backbone = Backbone::new(&root, &config.backbone);
        let modules = match config.architecture {
            Architecture::Global => Modules::Global(Box::new(GlobalModules::new(
                &root,
                &config,
                backbone.out_channels(),
            ))),
            Architecture::Bev => Modules::Bev(Box::new(BevModules::new(
                &root,
                &config,
                backbone.out_channels(),
            ))),
        };
        let heads = Heads::new(&root, d, config.architecture == Architecture::Bev);
        let appearance = config
            .appearance
            .as_ref()
            .map(|a| AppearanceHead::new(&(&root / "appearance"), a));
        Ok(Self {
            config,
            vs,
            channels_last: false,
            compute_kind: Kind::Float,
            backbone,
            modules,
            heads,
            appearance,
        })
    }

    /// Switches to the channels-last layout, oneDNN's fastest for CPU convolutions, for
    /// inference and training (after loading weights: the layout of loaded tensors is whatever
    /// the file gave; loading into a converted model keeps its layout).
    pub fn use_channels_last(&mut self) {
        memory_format::convert_var_store(&self.vs);
        self.channels_last = true;
    }

    /// Lays the model out for inference in `kind` (fp32 or bf16): channels-last weights, each
    /// conv-BN pair folded into one conv, and the backbone's, BEV encoder's and dense head's
    /// weights converted once, so no step converts a weight. Such a model is for inference
    /// only: its var store holds `kind` weights, and checkpoints are copied from their files.
    pub fn prepare_for_inference(&mut self, kind: Kind) {
        self.use_channels_last();
        self.backbone.fold_batch_norm(kind);
        if let Modules::Bev(bev) = &mut self.modules {
            bev.encoder.fold_batch_norm(kind);
        }
        if kind != Kind::Float {
            memory_format::convert_kind(&self.vs, &["backbone.", "bev."], kind);
        }
        self.compute_kind = kind;
    }

    /// The kind `prepare_for_inference` chose (fp32 for a training model).
    pub fn compute_kind(&self) -> Kind {
        self.compute_kind
    }

    /// The learned appearance head, in a checkpoint that has one.
    pub fn appearance(&self) -> Option<&AppearanceHead> {
        self.appearance.as_ref()
    }

    pub fn config(&self) -> &ModelConfig {
        &self.config
    }

    pub fn var_store(&self) -> &nn::VarStore {
        &self.vs
    }

    pub fn var_store_mut(&mut self) -> &mut nn::VarStore {
        &mut self.vs
    }

    pub fn device(&self) -> Device {
        self.vs.device()
    }

    /// The normalized ↔ metres conversion for a scene.
    pub fn codec(&self, scene: &SceneGeometry) -> CylinderCodec {
        CylinderCodec::new(scene.area, self.config.cylinder_bounds.clone())
    }

    /// Builds a session's cache: cameras scaled to the model's input size, then the encodings
    /// and sampling grids that depend only on the calibration.
    pub fn prepare(&self, scene: &SceneGeometry) -> anyhow::Result<SceneCache> {
        let [width, height] = self.config.image_size;
        let cameras: Vec<_> = scene
            .cameras
            .iter()
            .map(|c| c.scaled_to(width, height))
            .collect();
        let v = cameras.len() as i64;
        let max = self.config.positional.max_cameras;
        let embeds_cameras = self.config.positional.camera;
        if let Some(&slot) = scene
            .camera_slots
            .iter()
            .find(|&&s| embeds_cameras && s >= max)
        {
            bail!("scene field `camera_slots`: slot {slot} exceeds the model's max_cameras {max}");
        }
        let device = self.device();
        let stride = self.backbone.stride();
        let feature_hw = feature_size(height as i64, width as i64, stride);
        let mut cache = SceneCache {
            architecture: self.config.architecture,
            image_hw: [height as i64, width as i64],
            feature_hw,
            num_cameras: v,
            area: scene.area,
            camera_slots: Tensor::from_slice(&scene.camera_slots).to_device(device),
            sine2d: None,
            ground: None,
            bev: None,
            colours: None,
            cameras: Vec::new(),
            absent_views: None,
        };
        match &self.modules {
            Modules::Global(global) => {
                let d = self.config.d_model;
                if self.config.positional.sine2d {
                    cache.sine2d = Some(
                        sine2d(feature_hw[0], feature_hw[1], d, device)
                            .flatten(1, 2)
                            .transpose(0, 1),
                    );
                }
                cache.ground = global
                    .ground_embed
                    .as_ref()
                    .map(|g| g.rays(&cameras, scene.area, feature_hw, stride, device));
            }
            Modules::Bev(_) => {
                let bev_config = self.config.bev();
                let grid = BevGrid::new(scene.area, bev_config.cell_size);
                let cells = grid.rows * grid.columns;
                if self.config.queries.count > cells {
                    bail!(
                        "model field `queries.count`: {} proposals exceed the {cells} cells of the BEV grid",
                        self.config.queries.count
                    );
                }
                cache.bev = Some(BevSamplingGrid::new(
                    &cameras,
                    grid,
                    &bev_config.heights,
                    feature_hw,
                    stride,
                    device,
                ));
                cache.colours = bev_config
                    .association
                    .as_ref()
                    .filter(|a| !a.colour_heights.is_empty())
                    .map(|a| {
                        colour_grid(&cameras, grid, &a.colour_heights, cache.image_hw, device)
                    });
            }
        }
        cache.cameras = cameras;
        Ok(cache)
    }

    /// One timestep. images [V, 3, H, W] RGB in [0, 1] at the model's image size, cameras in
    /// the cache's order; `train` enables dropout and batch-norm updates.
    pub fn forward(
        &self,
        images: &Tensor,
        cache: &SceneCache,
        tracks: &TrackQueries,
        train: bool,
    ) -> anyhow::Result<ModelOutput> {
        let step = StepInput {
            images,
            cache,
            tracks,
            decode: true,
            previous: None,
            gap: 1.0,
            associate: true,
        };
        let mut outputs = self.forward_batch(&[step], train)?;
        Ok(outputs.pop().expect("one output per step"))
    }

    /// Timesteps of several sessions as one forward: the backbone runs once over every
    /// session's cameras (one convolution batch), then each session's own scene geometry,
    /// track queries and heads. Each output equals what `forward` gives for that step alone.
    pub fn forward_batch(
        &self,
        steps: &[StepInput<'_>],
        train: bool,
    ) -> anyhow::Result<Vec<ModelOutput>> {
        let device = self.device();
        let mut images = Vec::with_capacity(steps.len());
        let mut tracks = Vec::with_capacity(steps.len());
        for step in steps {
            self.check_step(step)?;
            images.push(step.images.to_kind(Kind::Float).to_device(device));
            tracks.push(TrackQueries {
                embeddings: step
                    .tracks
                    .embeddings
                    .to_kind(Kind::Float)
                    .to_device(device),
                cylinders: step.tracks.cylinders.to_kind(Kind::Float).to_device(device),
            });
        }
        let images = if images.len() == 1 {
            images.pop().expect("one step")
        } else {
            Tensor::cat(&images, 0)
        };
        let features = self.backbone_features(&images, train);
        let inputs = images;
        let mut first_camera = 0;
        let mut outputs = Vec::with_capacity(steps.len());
        for (step, tracks) in steps.iter().zip(&tracks) {
            let v = step.cache.num_cameras;
            let features = features.narrow(0, first_camera, v);
            let images = inputs.narrow(0, first_camera, v);
            first_camera += v;
            outputs.push(match &self.modules {
                Modules::Global(global) => {
                    self.forward_global(global, &features, step.cache, tracks, train)
                }
                Modules::Bev(bev) => {
                    self.forward_bev(bev, &features, &images, step, tracks, train)?
                }
            });
        }
        Ok(outputs)
    }

    /// The backbone's multiply-adds for one camera at the model's image size (`None` for a
    /// ResNet).
    pub fn backbone_multiply_adds(&self) -> Option<i64> {
        let [width, height] = self.config.image_size;
        self.backbone.multiply_adds([height as i64, width as i64])
    }

    /// images [N, 3, H, W] → the backbone's features [N, C, h, w] in fp32.
    pub fn backbone_features(&self, images: &Tensor, train: bool) -> Tensor {
        let images = if self.channels_last {
            memory_format::to_channels_last(images)
        } else {
            images.shallow_clone()
        };
        self.backbone
            .forward_t(&images, train, self.compute_kind)
            .to_kind(Kind::Float)
    }

    fn check_step(&self, step: &StepInput<'_>) -> anyhow::Result<()> {
        let (cache, tracks) = (step.cache, step.tracks);
        if cache.architecture != self.config.architecture {
            bail!(
                "scene cache: prepared by a {:?} model, used with a {:?} model",
                cache.architecture,
                self.config.architecture
            );
        }
        let size = step.images.size();
        let expected = [cache.num_cameras, 3, cache.image_hw[0], cache.image_hw[1]];
        if size != expected {
            bail!(
                "images: expected shape {expected:?} (cameras, RGB, height, width), got {size:?}"
            );
        }
        let d = self.config.d_model;
        if tracks.embeddings.size() != [tracks.len(), d]
            || tracks.cylinders.size() != [tracks.len(), 4]
        {
            bail!(
                "track queries: expected embeddings [T, {d}] and cylinders [T, 4], got {:?} and {:?}",
                tracks.embeddings.size(),
                tracks.cylinders.size()
            );
        }
        Ok(())
    }

    /// (name, shape) of every saved tensor (parameters and batch-norm statistics), sorted.
    pub fn parameter_shapes(&self) -> Vec<(String, Vec<i64>)> {
        let mut shapes: Vec<_> = self
            .vs
            .variables()
            .into_iter()
            .map(|(name, tensor)| (name, tensor.size()))
            .collect();
        shapes.sort();
        shapes
    }

    /// Learned parameters (excluding batch-norm statistics and frozen tensors).
    pub fn trainable_parameter_count(&self) -> i64 {
        self.vs
            .trainable_variables()
            .iter()
            .map(|t| t.numel() as i64)
            .sum()
    }
}
