//! Parameters by name: reading every trainable tensor of a module out as `f32` data, and
//! writing named data back in.
//!
//! Names are burn's module paths (`encoder.blocks.0.attn.qkv.weight`). They are stable across
//! processes, unlike burn's `ParamId`s, which are drawn at random when a module is built; that is
//! why the checkpoint and the optimiser state ([`crate::optim`]) key everything by path.

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::optim::GradientsParams;
use burn::tensor::{Tensor, TensorData};
use std::collections::BTreeMap;

/// One parameter's values, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedTensor {
    /// Shape.
    pub shape: Vec<usize>,
    /// Values, `shape.iter().product()` of them.
    pub data: Vec<f32>,
}

/// Tracks the module path while a visitor or mapper walks a module tree.
#[derive(Debug, Default, Clone)]
pub struct PathStack(Vec<String>);

impl PathStack {
    /// Enters a child module or field.
    pub fn push(&mut self, name: &str) {
        self.0.push(name.to_string());
    }
    /// Leaves it.
    pub fn pop(&mut self) {
        self.0.pop();
    }
    /// The dotted path of the current position.
    pub fn joined(&self) -> String {
        self.0.join(".")
    }
    /// The innermost name (`weight`, `bias`, `gamma`, …).
    pub fn leaf(&self) -> &str {
        self.0.last().map(String::as_str).unwrap_or("")
    }
}

struct Collector {
    path: PathStack,
    out: BTreeMap<String, NamedTensor>,
}

impl ModuleVisitor for Collector {
    fn enter_module(&mut self, name: &str, _: &str) {
        self.path.push(name);
    }
    fn exit_module(&mut self, _: &str, _: &str) {
        self.path.pop();
    }
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let t = param.val();
        let shape = t.dims().to_vec();
        // A tensor of our own making always reads back as f32; an unreadable one is skipped and
        // then reported missing by `load_params`, never a panic here.
        if let Ok(data) = t.into_data().convert::<f32>().try_to_vec::<f32>() {
            self.out.insert(self.path.joined(), NamedTensor { shape, data });
        }
    }
}

/// The values of `t` as f32. Reading back can fail only for a backend that cannot hand its
/// data over; that is an error naming `what`, never an empty vector standing in for the data.
pub fn read_f32<const D: usize>(t: Tensor<D>, what: &'static str) -> crate::error::Result<Vec<f32>> {
    t.into_data()
        .convert::<f32>()
        .try_to_vec::<f32>()
        .map_err(|e| crate::error::LearnError::TensorRead { what, reason: format!("{e:?}") })
}

/// The values of `t` as f64 (see [`read_f32`]).
pub fn read_f64<const D: usize>(t: Tensor<D>, what: &'static str) -> crate::error::Result<Vec<f64>> {
    Ok(read_f32(t, what)?.into_iter().map(f64::from).collect())
}

/// Every float parameter of `module`, by path.
pub fn collect_params<M: Module>(module: &M) -> BTreeMap<String, NamedTensor> {
    let mut c = Collector { path: PathStack::default(), out: BTreeMap::new() };
    module.visit(&mut c);
    c.out
}

struct GradCollector<'a> {
    path: PathStack,
    grads: &'a GradientsParams,
    out: BTreeMap<String, NamedTensor>,
}

impl ModuleVisitor for GradCollector<'_> {
    fn enter_module(&mut self, name: &str, _: &str) {
        self.path.push(name);
    }
    fn exit_module(&mut self, _: &str, _: &str) {
        self.path.pop();
    }
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if let Some(g) = self.grads.get::<D>(param.id) {
            let shape = g.dims().to_vec();
            if let Ok(data) = g.into_data().convert::<f32>().try_to_vec::<f32>() {
                self.out.insert(self.path.joined(), NamedTensor { shape, data });
            }
        }
    }
}

/// The gradient of every parameter of `module` present in `grads`, by path.
pub fn collect_grads<M: Module>(module: &M, grads: &GradientsParams) -> BTreeMap<String, NamedTensor> {
    let mut c = GradCollector { path: PathStack::default(), grads, out: BTreeMap::new() };
    module.visit(&mut c);
    c.out
}

struct Loader<'a> {
    path: PathStack,
    src: &'a BTreeMap<String, NamedTensor>,
    used: usize,
    errors: Vec<String>,
}

impl ModuleMapper for Loader<'_> {
    fn enter_module(&mut self, name: &str, _: &str) {
        self.path.push(name);
    }
    fn exit_module(&mut self, _: &str, _: &str) {
        self.path.pop();
    }
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let name = self.path.joined();
        let Some(src) = self.src.get(&name) else {
            self.errors.push(format!("missing tensor {name}"));
            return param;
        };
        let expected = param.lazy_shape().dims::<D>().to_vec();
        if src.shape != expected || src.data.len() != expected.iter().product::<usize>() {
            self.errors.push(format!("{name}: shape {:?}, expected {expected:?}", src.shape));
            return param;
        }
        self.used += 1;
        let data = TensorData::new(src.data.clone(), src.shape.clone());
        param.map(|t| {
            let rg = t.is_require_grad();
            Tensor::<D>::from_data(data, &t.device()).set_require_grad(rg)
        })
    }
}

/// `module` with every float parameter replaced by the tensor of the same path in `src`.
///
/// Fails, naming the offenders, when a parameter is missing, a shape differs, or `src` holds
/// tensors the module does not have.
pub fn load_params<M: Module>(module: M, src: &BTreeMap<String, NamedTensor>) -> Result<M, String> {
    let mut l = Loader { path: PathStack::default(), src, used: 0, errors: Vec::new() };
    let module = module.map(&mut l);
    if l.errors.is_empty() && l.used != src.len() {
        let known = collect_params(&module);
        let extra: Vec<_> = src.keys().filter(|k| !known.contains_key(*k)).cloned().collect();
        l.errors.push(format!("unexpected tensors {extra:?}"));
    }
    if l.errors.is_empty() {
        Ok(module)
    } else {
        Err(l.errors.join("; "))
    }
}
