//! The pass library's front door: a [`Pass`] trait and a registry from a pass's `kind` to its code.
//!
//! A kind names its WGSL (a few files concatenated, shared modules first) and a constructor. The
//! registry parses and validates each kind's shader once and hands the result to both the binding
//! check and the executor.

use std::sync::{Arc, OnceLock};

use fg_graph::desc::Usage;
use fg_graph::graph::{Graph, PassId, Span, usage_name};
use fg_graph::schedule::Schedule;

use crate::resources::Bound;
use crate::scene::Scene;
use crate::shader::{CheckedShader, check_shader};

/// One pass implementation. Created once per graph pass (pipelines included); records every frame.
pub trait Pass {
    /// Records the pass into `encoder`. `inputs` holds the physical resources of the pass's declared
    /// accesses, in declaration order, and group 0 bound to its bindable ones.
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>);

    /// What the pass had to leave out or approximate so far in this run (a limit it hit, say),
    /// for the run report and the command line. Nothing by default.
    fn warnings(&self) -> Vec<String> {
        Vec::new()
    }
}

/// What a pass may touch when it records: its declared accesses, nothing else.
pub struct PassInputs<'a> {
    /// The graph name of the pass.
    pub name: &'a str,
    /// The label of what it records: its graph name and the submission's frame, `"tonemap [frame 1]"`.
    /// Give it to the render or compute pass it opens (wgpu makes the label a debug group around
    /// the pass), or, for commands outside a pass, to `CommandEncoder::insert_debug_marker`.
    /// Encoder-level debug groups crash Mesa 22.3's lavapipe; groups and markers inside a pass do not.
    pub label: &'a str,
    /// One per declared access, in the order the description lists them (reads, then writes).
    pub resources: &'a [(Usage, Bound)],
    /// `@group(0)`: the bindable accesses (sampled, storage, uniform), bound as the shader declares them.
    pub bind_group: Option<&'a wgpu::BindGroup>,
    /// Frame index since the run started (history parity, jitter, once-only work).
    pub frame: u64,
    /// The scene frame this frame shows: its camera and world time (`ExecOptions::scene_clock`).
    pub scene_frame: u64,
    /// The scene frame the frame before showed (equal to `scene_frame` while the scene is held).
    pub previous_scene_frame: u64,
    /// Dynamic resolution: per axis the share of every full-size target the passes before TAA
    /// render (`execute::render_scale`; `[1.0, 1.0]` renders all of it). Those passes draw into
    /// the top-left rectangle of that share ([`PassInputs::set_viewport`]); TAA upsamples it.
    pub render_scale: [f32; 2],
}

impl PassInputs<'_> {
    /// Whether the frame renders a sub-rectangle of its targets.
    pub fn scaled(&self) -> bool {
        self.render_scale != [1.0, 1.0]
    }

    /// Restricts `pass` to the rendered rectangle of a target of `size` texels (fractional for
    /// the targets smaller than the output, so a fullscreen uv in [0, 1] spans the same share of
    /// every target). Nothing at full resolution: the default viewport, bit for bit.
    pub fn set_viewport(&self, pass: &mut wgpu::RenderPass<'_>, size: (u32, u32)) {
        if self.scaled() {
            let width = size.0 as f32 * self.render_scale[0];
            let height = size.1 as f32 * self.render_scale[1];
            pass.set_viewport(0.0, 0.0, width, height, 0.0, 1.0);
        }
    }

    /// [`PassInputs::set_viewport`] for the `n`-th declared access with `usage` (mip 0's size).
    pub fn set_viewport_of(&self, pass: &mut wgpu::RenderPass<'_>, usage: Usage, n: usize) {
        if let Some(texture) = self.nth(usage, n).and_then(|b| b.texture()) {
            self.set_viewport(pass, (texture.width(), texture.height()));
        }
    }

    /// The `n`-th declared access with `usage`.
    pub fn nth(&self, usage: Usage, n: usize) -> Option<&Bound> {
        self.resources
            .iter()
            .filter(|(u, _)| *u == usage)
            .map(|(_, b)| b)
            .nth(n)
    }
}

/// What a pass gets when it is created.
pub struct SetupContext<'a> {
    pub device: &'a wgpu::Device,
    pub queue: &'a wgpu::Queue,
    pub graph: &'a Graph,
    pub schedule: &'a Schedule,
    pub pass: PassId,
    /// The kind's shader module and its checked form, when the kind has a shader.
    pub shader: Option<(&'a wgpu::ShaderModule, &'a CheckedShader)>,
    /// Layout of `@group(0)`, when the shader binds graph resources.
    pub resource_layout: Option<&'a wgpu::BindGroupLayout>,
    pub scene: &'a Scene,
}

impl SetupContext<'_> {
    pub fn name(&self) -> &str {
        &self.graph.pass(self.pass).name
    }

    /// The pass's `params`, deserialised; `T::default()` when the description gives none.
    /// Errors point at the parameter's line and column in the frame file.
    pub fn params<T: serde::de::DeserializeOwned + Default>(&self) -> Result<T, SetupError> {
        self.params_of(self.pass)
    }

    /// Another pass's `params` (for the pairs of params two passes must agree on), with errors
    /// pointing at that pass's params.
    pub fn params_of<T: serde::de::DeserializeOwned + Default>(
        &self,
        pass: PassId,
    ) -> Result<T, SetupError> {
        let pass = self.graph.pass(pass);
        let Some(params) = &pass.params else {
            return Ok(T::default());
        };
        fg_graph::parse::ron_options()
            .from_str::<T>(&params.text)
            .map_err(|e| {
                let start =
                    fg_graph::error::offset_of(&params.text, e.span.start.line, e.span.start.col);
                let end = fg_graph::error::offset_of(&params.text, e.span.end.line, e.span.end.col);
                // A value's own refusal (a choice it does not have) names the field it is of.
                let message = match (&e.code, field_before(&params.text, start)) {
                    (ron::Error::Message(m), Some(field)) => format!("{field} {m}"),
                    _ => e.code.to_string(),
                };
                SetupError::Params {
                    pass: pass.name.to_string(),
                    span: params.offset + start..params.offset + end.max(start),
                    message,
                }
            })
    }

    /// The pass's declared params ([`crate::decl::params!`]), deserialised and range-checked;
    /// a value out of its range is refused at its line.
    pub fn checked_params<T: crate::decl::Params>(&self) -> Result<T, SetupError> {
        let params: T = self.params()?;
        params
            .check()
            .map_err(|(name, message)| self.param_error(name, message))?;
        Ok(params)
    }

    /// An error about param `name`, pointing at it in the frame file (at the pass when the
    /// frame does not give it).
    pub fn param_error(&self, name: &str, message: impl Into<String>) -> SetupError {
        self.param_error_of(self.pass, name, message)
    }

    /// [`SetupContext::param_error`] about another pass's param.
    pub fn param_error_of(
        &self,
        pass: PassId,
        name: &str,
        message: impl Into<String>,
    ) -> SetupError {
        let pass = self.graph.pass(pass);
        let span = pass
            .params
            .as_ref()
            .and_then(|p| field_span(&p.text, name).map(|s| p.offset + s.start..p.offset + s.end))
            .unwrap_or_else(|| pass.span.clone());
        SetupError::Pass {
            pass: pass.name.to_string(),
            span,
            message: message.into(),
        }
    }

    /// Refuses a pass whose accesses are not the kind's `signature`: for each usage, as many
    /// accesses as the signature has slots of it, and none of a usage it does not list.
    pub fn check_signature(&self, signature: &[crate::decl::Slot]) -> Result<(), SetupError> {
        self.check_signature_for(signature, &[]).map(|_| ())
    }

    /// [`SetupContext::check_signature`] for a signature with optional slots: `required` lists
    /// the conditions (the slots' `when`) that the pass's params make hold, whose slots it must
    /// declare; a missing one is an error at the param the condition names (`blur:
    /// "reference"`: at `blur`). Returns the optional slots the pass declares.
    pub fn check_signature_for(
        &self,
        signature: &[crate::decl::Slot],
        required: &[&str],
    ) -> Result<crate::decl::Declared, SetupError> {
        let usages: Vec<Usage> = self
            .graph
            .accesses_of(self.pass)
            .iter()
            .map(|a| a.usage)
            .collect();
        let kind = &self.graph.pass(self.pass).kind;
        crate::decl::check_accesses(kind, signature, &usages, required).map_err(|e| {
            match e.required.and_then(|when| when.split_once(':')) {
                Some((param, _)) => self.param_error(param.trim(), e.message),
                None => self.error(e.message),
            }
        })
    }

    /// Another pass's declared params, deserialised and range-checked, with errors pointing at
    /// that pass's params (for the params two passes share).
    pub fn checked_params_of<T: crate::decl::Params>(&self, pass: PassId) -> Result<T, SetupError> {
        let params: T = self.params_of(pass)?;
        params
            .check()
            .map_err(|(name, message)| self.param_error_of(pass, name, message))?;
        Ok(params)
    }

    /// Refuses any `params`: for kinds that take none, so a misspelt or misplaced parameter is an
    /// error at its line, not silently ignored.
    pub fn no_params(&self) -> Result<(), SetupError> {
        self.checked_params::<crate::decl::NoParams>().map(|_| ())
    }

    /// The shader module; an error for a kind that has none.
    pub fn shader_module(&self) -> Result<&wgpu::ShaderModule, SetupError> {
        self.shader
            .map(|(module, _)| module)
            .ok_or_else(|| self.error("the kind has no shader"))
    }

    /// Refuses a pass that does not declare exactly `count` accesses with `usage`.
    pub fn expect(&self, usage: Usage, count: usize) -> Result<(), SetupError> {
        let found = self
            .graph
            .accesses_of(self.pass)
            .iter()
            .filter(|a| a.usage == usage)
            .count();
        if found == count {
            return Ok(());
        }
        let kind = &self.graph.pass(self.pass).kind;
        Err(self.error(format!(
            "a '{kind}' pass declares {count} {} access(es), this one {found}",
            usage_name(usage)
        )))
    }

    /// An error of the scene file this pass asked for (it points into that file).
    pub fn scene_error(&self, error: fg_scene::SceneError) -> SetupError {
        let pass = self.graph.pass(self.pass);
        SetupError::Scene {
            pass: pass.name.to_string(),
            span: pass.span.clone(),
            error: Box::new(error),
        }
    }

    /// An error about the frame's `inputs` field `field` that this pass reads, at that field.
    pub fn input_error(&self, field: &str, message: impl Into<String>) -> SetupError {
        let span = self.graph.inputs.span(field);
        SetupError::Pass {
            pass: self.graph.pass(self.pass).name.to_string(),
            span: if span.is_empty() {
                self.graph.pass(self.pass).span.clone()
            } else {
                span
            },
            message: format!("inputs.{field}: {}", message.into()),
        }
    }

    pub fn error(&self, message: impl Into<String>) -> SetupError {
        let pass = self.graph.pass(self.pass);
        SetupError::Pass {
            pass: pass.name.to_string(),
            span: pass.span.clone(),
            message: message.into(),
        }
    }
}

/// The field whose value the error at `offset` of a params text is about (`(mode: "x")`:
/// `mode`): ron puts a string's own error just inside its opening quote; a value's at its start.
pub(crate) fn field_before(text: &str, offset: usize) -> Option<&str> {
    let before = text.get(..offset)?.trim_end();
    let before = before.strip_suffix('"').unwrap_or(before).trim_end();
    let before = before.strip_suffix(':')?.trim_end();
    let start = before
        .rfind(|c: char| !(c.is_alphanumeric() || c == '_'))
        .map_or(0, |i| i + 1);
    Some(&before[start..]).filter(|f| !f.is_empty())
}

/// Where field `name` is written in a params text (its name), if it is.
fn field_span(text: &str, name: &str) -> Option<std::ops::Range<usize>> {
    let ident = |c: char| c.is_alphanumeric() || c == '_';
    text.match_indices(name)
        .map(|(i, _)| i)
        .find(|&i| {
            let end = i + name.len();
            !text[..i].ends_with(ident)
                && !text[end..].starts_with(ident)
                && text[end..].trim_start().starts_with(':')
        })
        .map(|i| i..i + name.len())
}

/// Why a pass could not be created.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SetupError {
    #[error("pass '{pass}': bad params: {message}")]
    Params {
        pass: String,
        span: Span,
        message: String,
    },
    #[error("pass '{pass}': {message}")]
    Pass {
        pass: String,
        span: Span,
        message: String,
    },
    /// The scene file the pass's params name is wrong: the error points into that file.
    #[error("pass '{pass}': scene: {error}")]
    Scene {
        pass: String,
        /// The pass in the frame file.
        span: Span,
        error: Box<fg_scene::SceneError>,
    },
    #[error(
        "pass '{pass}' has kind '{kind}', which the pass library does not have (it has: {known})"
    )]
    UnknownKind {
        pass: String,
        span: Span,
        kind: String,
        known: String,
    },
}

impl SetupError {
    /// Where in the frame file the error points (byte offsets).
    pub fn span(&self) -> Span {
        match self {
            SetupError::Params { span, .. }
            | SetupError::Pass { span, .. }
            | SetupError::Scene { span, .. }
            | SetupError::UnknownKind { span, .. } => span.clone(),
        }
    }
}

pub type Constructor = fn(&SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError>;

/// A pass implementation as the registry knows it.
#[derive(Clone)]
pub struct Kind {
    pub name: &'static str,
    /// WGSL sources, concatenated in order (shared modules first); empty for a kind without a shader.
    pub shader: Vec<&'static str>,
    pub create: Constructor,
    /// Work the kind does on its own accesses that their declared usages do not say, as the
    /// wgpu usages it needs on a texture it declares with a usage (`probe_capture` samples the
    /// cube mips it renders to filter the next). The executor ORs them into the texture's usages
    /// (`Resources::new`); empty for most kinds.
    pub internal_usages: &'static [(Usage, wgpu::TextureUsages)],
    /// The kind's declaration (params, settings uniform, signature, doc entry); `None` for a
    /// kind declared only by its code (kinds registered from outside, the ones not yet migrated).
    pub decl: Option<crate::decl::KindDecl>,
}

impl Kind {
    /// The wgpu usages the kind needs beyond `usage`'s own on a texture it declares with `usage`.
    pub fn internal_usage(&self, usage: Usage) -> wgpu::TextureUsages {
        self.internal_usages
            .iter()
            .filter(|(u, _)| *u == usage)
            .fold(wgpu::TextureUsages::empty(), |all, (_, extra)| all | *extra)
    }
}

/// A kind's shader, checked on first use: the checked module, or naga's message.
type ShaderCell = OnceLock<Result<Arc<CheckedShader>, String>>;

/// Pass kinds by name, with each kind's shader checked once.
pub struct Registry {
    kinds: Vec<(Kind, ShaderCell)>,
}

impl Registry {
    pub fn empty() -> Registry {
        Registry { kinds: Vec::new() }
    }

    /// The pass library that ships with fgc.
    pub fn builtin() -> Registry {
        let mut registry = Registry::empty();
        for kind in crate::passes::kinds() {
            registry.register(kind);
        }
        registry
    }

    /// Adds a kind, replacing one of the same name.
    pub fn register(&mut self, kind: Kind) {
        self.kinds.retain(|(k, _)| k.name != kind.name);
        self.kinds.push((kind, OnceLock::new()));
    }

    pub fn kind(&self, name: &str) -> Option<&Kind> {
        self.kinds.iter().map(|(k, _)| k).find(|k| k.name == name)
    }

    /// The declared kinds and their declarations, in registration order.
    pub fn decls(&self) -> Vec<(&'static str, crate::decl::KindDecl)> {
        self.kinds
            .iter()
            .filter_map(|(k, _)| Some((k.name, k.decl?)))
            .collect()
    }

    pub fn names(&self) -> Vec<&'static str> {
        self.kinds.iter().map(|(k, _)| k.name).collect()
    }

    /// The kind's shader, parsed and validated on first use. `Ok(None)` for a kind without one.
    pub fn shader(&self, name: &str) -> Result<Option<Arc<CheckedShader>>, String> {
        let Some((kind, cell)) = self.kinds.iter().find(|(k, _)| k.name == name) else {
            return Err(format!("no pass kind '{name}'"));
        };
        if kind.shader.is_empty() {
            return Ok(None);
        }
        cell.get_or_init(|| {
            check_shader(&format!("{name}.wgsl"), &kind.shader.concat()).map(Arc::new)
        })
        .clone()
        .map(Some)
    }
}
