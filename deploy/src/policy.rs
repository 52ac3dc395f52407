//! [`DeployPolicy`]: the deployable graph of a trained policy as plain
//! data (normalisers, networks, clips, action scale and offset), its own
//! forward pass, and its ONNX form both ways.
//!
//! The graph (inputs and outputs `[N, ·]` f32, N symbolic):
//!
//! ```text
//! x      = (obs[:, :I] − μ) / (√σ² + ε)               policy normaliser (I = actor input)
//! y      = actor(x)                                     Gemm (transB) → act → … → Gemm
//! raw / tracker:  a = Clip(y, ±action_clip)
//! latent:         Δz = Clip(y, ±latent_clip)
//!                 s  = (obs[:, :P] − μ_s) / (√σ_s² + ε)  the latent model's normaliser
//!                 z  = prior(s)[:, :d] + Δz
//!                 ẑ  = z / max(√Σ z², 1e-6)
//!                 a  = decoder([s | ẑ])
//! joint_targets = a · action_scale + offset             offset: q_default, or the input ref_joint_pos
//! ```
//!
//! Outputs: `action` `[N, 29]` (what the next observation's `prev_action`
//! holds) and `joint_targets` `[N, 29]` (rad, the PD targets). Weights are
//! the checkpoint's tensors under their own names (`actor.0.weight` `[out,
//! in]`, little-endian row-major raw data), so a file can be read back
//! into a [`DeployPolicy`] ([`DeployPolicy::from_onnx`]) only if
//! exporting that policy again gives the same file, byte for byte: the
//! runtime's forward pass is then the file's graph.

use crate::meta::{DeployMeta, FORMAT_VERSION, META_KEY, NetMeta, PolicyKind};
use crate::onnx::{GraphBuilder, ModelProto, decode, encode, float_values, model};
use faer::{Mat, MatRef};
use striker_nn::{Activation, Mlp, MlpBuilder, MlpWorkspace, RunningNorm, Threading};

/// `(x − mean) / den` per feature; `den = √var + ε` as [`RunningNorm`]
/// computes it in f32.
#[derive(Clone, Debug, PartialEq)]
pub struct Affine {
    pub mean: Vec<f32>,
    pub den: Vec<f32>,
}

impl Affine {
    /// The first `k` features of a running normaliser.
    pub fn leading(norm: &RunningNorm, k: usize) -> Self {
        Affine {
            mean: norm.mean()[..k].to_vec(),
            den: norm.var()[..k]
                .iter()
                .map(|v| v.sqrt() + norm.eps)
                .collect(),
        }
    }
    fn apply(&self, x: &mut Mat<f32>) {
        for j in 0..self.mean.len() {
            let (m, d) = (self.mean[j], self.den[j]);
            x.col_mut(j).iter_mut().for_each(|v| *v = (*v - m) / d);
        }
    }
}

/// The Stage II part of a latent boxer.
#[derive(Clone, Debug)]
pub struct LatentHead {
    /// The latent model's normaliser over the proprioception `P`.
    pub norm: Affine,
    pub prior: Mlp,
    pub decoder: Mlp,
    /// `d`.
    pub latent_dim: usize,
    /// The residual Δz is clipped to ± this per component.
    pub residual_clip: f32,
}

/// A deployable policy (module docs).
#[derive(Clone, Debug)]
pub struct DeployPolicy {
    pub meta: DeployMeta,
    /// The policy's normaliser over the actor's input (none if it trained without).
    pub norm: Option<Affine>,
    pub actor: Mlp,
    pub latent: Option<LatentHead>,
}

/// Scratch space of [`DeployPolicy::forward`]; after the first call of a
/// batch size, a call allocates nothing.
#[derive(Clone, Debug)]
pub struct DeployWorkspace {
    x: Mat<f32>,
    y: Mat<f32>,
    s: Mat<f32>,
    prior_out: Mat<f32>,
    dec_in: Mat<f32>,
    a: Mat<f32>,
    actor: MlpWorkspace,
    prior: MlpWorkspace,
    decoder: MlpWorkspace,
}

impl Default for DeployWorkspace {
    fn default() -> Self {
        DeployWorkspace {
            x: Mat::new(),
            y: Mat::new(),
            s: Mat::new(),
            prior_out: Mat::new(),
            dec_in: Mat::new(),
            a: Mat::new(),
            actor: MlpWorkspace::new(),
            prior: MlpWorkspace::new(),
            decoder: MlpWorkspace::new(),
        }
    }
}

/// Why a file is not a deployable policy of this crate's.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    #[error("not an ONNX model: {0}")]
    Decode(#[from] prost::DecodeError),
    #[error("no `{META_KEY}` metadata: not exported by striker")]
    NoMeta,
    #[error("metadata `{META_KEY}`: {0}")]
    Meta(String),
    #[error("metadata format {got}, this runtime reads {FORMAT_VERSION}")]
    Format { got: u32 },
    #[error("no initializer `{0}`")]
    Missing(String),
    #[error("initializer `{name}`: {got} floats, the metadata's network wants {want}")]
    Shape {
        name: String,
        got: usize,
        want: usize,
    },
    #[error("initializer `{0}` holds a NaN or an infinity")]
    NonFinite(String),
    #[error(
        "the graph is not the one its metadata describes (an edited or foreign file): re-export it"
    )]
    GraphMismatch,
}

/// The meta of a network.
pub fn net_meta(mlp: &Mlp) -> NetMeta {
    NetMeta {
        name: mlp.params().name().to_string(),
        dims: mlp.dims().to_vec(),
        activation: mlp.arch().activation.name().to_string(),
    }
}

fn clamp_all(m: &mut Mat<f32>, c: f32) {
    m.as_mut()
        .col_iter_mut()
        .for_each(|col| col.iter_mut().for_each(|v| *v = v.clamp(-c, c)));
}

fn forward_into(mlp: &Mlp, ws: &mut MlpWorkspace, x: MatRef<'_, f32>, out: &mut Mat<f32>) {
    let y = mlp.forward(ws, x);
    out.resize_with(y.nrows(), y.ncols(), |_, _| 0.0);
    out.copy_from(y);
}

impl DeployPolicy {
    /// The `obs` width and the action count.
    pub fn obs_dim(&self) -> usize {
        self.meta.obs_dim()
    }
    pub fn action_dim(&self) -> usize {
        self.meta.action_dim()
    }
    /// Whether the graph takes `ref_joint_pos` (the tracker's reference offset).
    pub fn takes_reference(&self) -> bool {
        self.meta.action_offset == "reference"
    }
    /// Sets every network's threading (a one-row control step: `Seq`).
    pub fn set_threading(&mut self, t: Threading) {
        self.actor.set_threading(t);
        if let Some(l) = &mut self.latent {
            l.prior.set_threading(t);
            l.decoder.set_threading(t);
        }
    }

    /// The graph on row-major `obs` `[B, O]` (and `ref_joint_pos` `[B,
    /// A]` for a reference offset; ignored otherwise): `action` and
    /// `joint_targets` `[B, A]` row-major.
    pub fn forward(
        &self,
        ws: &mut DeployWorkspace,
        obs: &[f32],
        ref_joint_pos: &[f32],
        action: &mut [f32],
        joint_targets: &mut [f32],
    ) {
        let (o, a_dim) = (self.obs_dim(), self.action_dim());
        let b = obs.len() / o;
        assert_eq!(obs.len(), b * o, "obs: rows of {o}");
        assert_eq!(action.len(), b * a_dim, "action: [{b}, {a_dim}]");
        assert_eq!(joint_targets.len(), b * a_dim, "joint_targets");
        let input = self.actor.in_dim();
        let obs = MatRef::from_row_major_slice(obs, b, o);
        ws.x.resize_with(b, input, |_, _| 0.0);
        ws.x.copy_from(obs.subcols(0, input));
        if let Some(n) = &self.norm {
            n.apply(&mut ws.x);
        }
        forward_into(&self.actor, &mut ws.actor, ws.x.as_ref(), &mut ws.y);
        match &self.latent {
            None => {
                let c = self.meta.action_clip.unwrap_or(f64::INFINITY) as f32;
                ws.a.resize_with(b, a_dim, |_, _| 0.0);
                ws.a.copy_from(ws.y.as_ref());
                clamp_all(&mut ws.a, c);
            }
            Some(l) => {
                let (p, d) = (l.norm.mean.len(), l.latent_dim);
                clamp_all(&mut ws.y, l.residual_clip);
                ws.s.resize_with(b, p, |_, _| 0.0);
                ws.s.copy_from(obs.subcols(0, p));
                l.norm.apply(&mut ws.s);
                forward_into(&l.prior, &mut ws.prior, ws.s.as_ref(), &mut ws.prior_out);
                ws.dec_in.resize_with(b, p + d, |_, _| 0.0);
                ws.dec_in
                    .as_mut()
                    .subcols_mut(0, p)
                    .copy_from(ws.s.as_ref());
                for i in 0..b {
                    let mut ss = 0.0f32;
                    for j in 0..d {
                        let z = ws.prior_out[(i, j)] + ws.y[(i, j)];
                        ws.dec_in[(i, p + j)] = z;
                        ss += z * z;
                    }
                    let n = ss.sqrt().max(striker_nn::latent::MIN_NORM);
                    for j in 0..d {
                        ws.dec_in[(i, p + j)] /= n;
                    }
                }
                forward_into(&l.decoder, &mut ws.decoder, ws.dec_in.as_ref(), &mut ws.a);
            }
        }
        let scale = self.meta.action_scale as f32;
        let reference = self.takes_reference();
        for i in 0..b {
            for j in 0..a_dim {
                let off = if reference {
                    ref_joint_pos[i * a_dim + j]
                } else {
                    self.meta.default_joint_pos[j] as f32
                };
                let a = ws.a[(i, j)];
                action[i * a_dim + j] = a;
                joint_targets[i * a_dim + j] = a * scale + off;
            }
        }
    }
}

/// Emits `mlp` on `x`: Gemm → activation → … → Gemm.
fn emit_mlp(g: &mut GraphBuilder, mlp: &Mlp, x: &str) -> String {
    let (values, tensors) = (mlp.params().values(), mlp.params().tensors());
    let named = |offset: usize| {
        let t = tensors
            .iter()
            .find(|t| t.offset == offset)
            .expect("a layer's tensor is in its table");
        (t.name.clone(), t.shape.clone(), &values[t.range()])
    };
    let mut h = x.to_string();
    for (l, layer) in mlp.layers().iter().enumerate() {
        let (wn, ws, wv) = named(layer.weight);
        let (bn, bs, bv) = named(layer.bias);
        let w = g.floats(&wn, &ws, wv);
        let b = g.floats(&bn, &bs, bv);
        h = g.gemm(&h, &w, &b);
        h = match mlp.activation_of(l) {
            Activation::Elu => g.elu(&h),
            Activation::Tanh => g.node("Tanh", &[&h], vec![], None),
            Activation::Relu => g.node("Relu", &[&h], vec![], None),
            Activation::Identity => h,
        };
    }
    h
}

/// Emits `(x − mean) / den` with initializers `{name}.mean`, `{name}.den`.
fn emit_norm(g: &mut GraphBuilder, n: &Affine, name: &str, x: &str) -> String {
    let k = n.mean.len();
    let m = g.floats(&format!("{name}.mean"), &[k], &n.mean);
    let d = g.floats(&format!("{name}.den"), &[k], &n.den);
    let c = g.binary("Sub", x, &m);
    g.binary("Div", &c, &d)
}

const POLICY_NORM: &str = "obs_norm";
const LATENT_NORM: &str = "latent.obs_norm";

impl DeployPolicy {
    /// The ONNX model (module docs), metadata included.
    pub fn to_onnx(&self) -> ModelProto {
        let (o, a_dim) = (self.obs_dim(), self.action_dim());
        let mut g = GraphBuilder::new(&format!("striker_{}", self.meta.kind.name()));
        let obs = g.input(
            "obs",
            o,
            "observation, the layout of metadata `striker.deploy` obs_layout",
        );
        let reference = self.takes_reference().then(|| {
            g.input(
                "ref_joint_pos",
                a_dim,
                "the reference clip's joint angles this step, rad, joint_order",
            )
        });
        let input = self.actor.in_dim();
        let mut x = if input < o {
            g.slice(&obs, 1, 0, input as i64)
        } else {
            obs.clone()
        };
        if let Some(n) = &self.norm {
            x = emit_norm(&mut g, n, POLICY_NORM, &x);
        }
        let y = emit_mlp(&mut g, &self.actor, &x);
        let a = match &self.latent {
            None => match self.meta.action_clip {
                Some(c) => g.clip(&y, -(c as f32), c as f32),
                None => y,
            },
            Some(l) => {
                let (p, d) = (l.norm.mean.len(), l.latent_dim);
                let dz = g.clip(&y, -l.residual_clip, l.residual_clip);
                let s = g.slice(&obs, 1, 0, p as i64);
                let s = emit_norm(&mut g, &l.norm, LATENT_NORM, &s);
                let prior = emit_mlp(&mut g, &l.prior, &s);
                let mu = g.slice(&prior, 1, 0, d as i64);
                let z = g.binary("Add", &mu, &dz);
                let ss = g.row_sum_square(&z);
                let norm = g.node("Sqrt", &[&ss], vec![], None);
                let floor = g.floats("latent.min_norm", &[], &[striker_nn::latent::MIN_NORM]);
                let norm = g.binary("Max", &norm, &floor);
                let z_hat = g.binary("Div", &z, &norm);
                let dec_in = g.concat(&[&s, &z_hat], 1);
                emit_mlp(&mut g, &l.decoder, &dec_in)
            }
        };
        let scale = g.floats("action_scale", &[], &[self.meta.action_scale as f32]);
        let scaled = g.binary("Mul", &a, &scale);
        let offset = match reference {
            Some(r) => r,
            None => {
                let q: Vec<f32> = self
                    .meta
                    .default_joint_pos
                    .iter()
                    .map(|&v| v as f32)
                    .collect();
                g.floats("default_joint_pos", &[a_dim], &q)
            }
        };
        let targets = g.binary("Add", &scaled, &offset);
        g.output(
            &a,
            "action",
            a_dim,
            "the action, prev_action of the next observation",
        );
        g.output(
            &targets,
            "joint_targets",
            a_dim,
            "PD joint targets, rad, joint_order",
        );
        let doc = format!(
            "striker {} policy of {} ({}); inputs obs{}; outputs action, joint_targets",
            self.meta.kind.name(),
            self.meta.provenance.run,
            self.meta.robot,
            if self.takes_reference() {
                ", ref_joint_pos"
            } else {
                ""
            },
        );
        model(g.finish(), &doc, self.meta.entries())
    }

    /// The file's bytes.
    pub fn to_onnx_bytes(&self) -> Vec<u8> {
        encode(&self.to_onnx())
    }

    /// Reads a file this crate wrote: its metadata, then each network
    /// from the initializers, checked against the metadata; then the
    /// graph exported again must equal the file's (so the forward pass is
    /// the file's graph).
    pub fn from_onnx(bytes: &[u8]) -> Result<Self, ImportError> {
        let file = decode(bytes)?;
        let text = file
            .metadata_props
            .iter()
            .find(|e| e.key == META_KEY)
            .ok_or(ImportError::NoMeta)?;
        let meta: DeployMeta =
            serde_json::from_str(&text.value).map_err(|e| ImportError::Meta(e.to_string()))?;
        if meta.format != FORMAT_VERSION {
            return Err(ImportError::Format { got: meta.format });
        }
        check_meta(&meta)?;
        let graph = file.graph.as_ref().ok_or(ImportError::GraphMismatch)?;
        let init = |name: &str, want: usize| -> Result<Vec<f32>, ImportError> {
            let t = graph
                .initializer
                .iter()
                .find(|t| t.name == name)
                .ok_or_else(|| ImportError::Missing(name.into()))?;
            let v = float_values(t).ok_or_else(|| ImportError::Missing(name.into()))?;
            if v.len() != want {
                return Err(ImportError::Shape {
                    name: name.into(),
                    got: v.len(),
                    want,
                });
            }
            if v.iter().any(|x| !x.is_finite()) {
                return Err(ImportError::NonFinite(name.into()));
            }
            Ok(v)
        };
        let net = |m: &NetMeta| -> Result<Mlp, ImportError> {
            let n = m.dims.len();
            let act = Activation::from_name(&m.activation)
                .ok_or_else(|| ImportError::Meta(format!("activation `{}`", m.activation)))?;
            let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
            let mut mlp = MlpBuilder::new(m.dims[0])
                .name(m.name.clone())
                .hidden(&m.dims[1..n - 1])
                .activation(act)
                .output(m.dims[n - 1])
                .build(&mut rng);
            let tensors = mlp.params().tensors().to_vec();
            for t in tensors {
                let v = init(&t.name, t.len())?;
                mlp.params_mut().values_mut()[t.range()].copy_from_slice(&v);
            }
            Ok(mlp)
        };
        let affine = |name: &str, k: usize| -> Result<Affine, ImportError> {
            Ok(Affine {
                mean: init(&format!("{name}.mean"), k)?,
                den: init(&format!("{name}.den"), k)?,
            })
        };
        let actor = net(&meta.nets[0])?;
        let has_norm = graph
            .initializer
            .iter()
            .any(|t| t.name == format!("{POLICY_NORM}.mean"));
        let norm = if has_norm {
            Some(affine(POLICY_NORM, actor.in_dim())?)
        } else {
            None
        };
        let latent = match meta.kind {
            PolicyKind::LatentBoxer => {
                let (prior, decoder) = (net(&meta.nets[1])?, net(&meta.nets[2])?);
                Some(LatentHead {
                    norm: affine(LATENT_NORM, prior.in_dim())?,
                    latent_dim: meta.latent_dim.unwrap_or(0),
                    residual_clip: meta.latent_clip.unwrap_or(0.0) as f32,
                    prior,
                    decoder,
                })
            }
            _ => None,
        };
        let policy = DeployPolicy {
            meta,
            norm,
            actor,
            latent,
        };
        let again = policy.to_onnx();
        if again.graph != file.graph
            || again.metadata_props != file.metadata_props
            || again.opset_import != file.opset_import
            || again.ir_version != file.ir_version
        {
            return Err(ImportError::GraphMismatch);
        }
        Ok(policy)
    }
}

/// Sizes within reason and shapes that fit together, before any network
/// is built from the metadata (a file is input).
fn check_meta(m: &DeployMeta) -> Result<(), ImportError> {
    let bad = |what: String| Err(ImportError::Meta(what));
    let a = m.action_dim();
    if a == 0 || a > 256 {
        return bad(format!("{a} joints"));
    }
    if m.obs_dim() == 0 || m.obs_dim() > 4096 {
        return bad(format!("obs width {}", m.obs_dim()));
    }
    let want_nets = if m.kind == PolicyKind::LatentBoxer {
        3
    } else {
        1
    };
    if m.nets.len() != want_nets {
        return bad(format!("{} networks for a {}", m.nets.len(), m.kind.name()));
    }
    for n in &m.nets {
        if n.dims.len() < 2 || n.dims.len() > 10 || n.dims.iter().any(|&d| d == 0 || d > 4096) {
            return bad(format!("network `{}` dims {:?}", n.name, n.dims));
        }
    }
    for (what, len) in [
        ("kp", m.kp.len()),
        ("kd", m.kd.len()),
        ("default_joint_pos", m.default_joint_pos.len()),
    ] {
        if len != a {
            return bad(format!("{what} has {len} values for {a} joints"));
        }
    }
    if m.kind == PolicyKind::LatentBoxer && m.latent_dim.is_none_or(|d| d == 0 || d > 1024) {
        return bad(format!("latent_dim {:?}", m.latent_dim));
    }
    Ok(())
}
