//! The tape: a list of array-valued nodes evaluated eagerly, differentiated in
//! reverse. Buffers are recycled across [`Tape::clear`], so a tape reused for
//! repeated evaluations of one energy stops allocating its arrays after the
//! first one.

use std::cell::{Ref, RefCell};
use std::collections::HashMap;
use std::fmt;
use std::ops::Range;

use crate::ops::{Op, add_into};
use crate::{Scalar, View};

/// A handle to a node of a [`Tape`]: an array of `rows × cols` scalars, row-major.
#[derive(Clone, Copy)]
pub struct Var<'t, T: Scalar> {
    pub(crate) tape: &'t Tape<T>,
    pub(crate) id: usize,
}

impl<T: Scalar> fmt::Debug for Var<'_, T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (r, c) = self.shape();
        write!(f, "Var#{}({r}x{c})", self.id)
    }
}

pub(crate) struct Node<T> {
    rows: usize,
    cols: usize,
    pub(crate) value: Vec<T>,
    /// What the op's forward pass kept for its backward pass.
    saved: Vec<T>,
    op: Op<T>,
    /// The node's inputs: a range of [`Inner::inputs`].
    inputs: Range<usize>,
    /// The node depends on an input variable.
    needs_grad: bool,
}

impl<T: Scalar> Node<T> {
    pub(crate) fn view(&self) -> View<'_, T> {
        View {
            data: &self.value,
            rows: self.rows,
            cols: self.cols,
        }
    }
    fn name(&self) -> &'static str {
        match self.op.rule() {
            Some(rule) => rule.name(),
            None if self.needs_grad => "input",
            None => "constant",
        }
    }
}

/// Where the finite-value guard first saw a NaN or an infinity.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NonFinite {
    /// Index of the node on the tape (for an adjoint: the node whose backward
    /// pass wrote it into one of its inputs).
    pub node: usize,
    /// Name of the op that produced it.
    pub op: &'static str,
    /// Flat (row-major) index of the first bad element (for an adjoint: in
    /// the input's adjoint).
    pub element: usize,
    /// True when the bad value is an adjoint (backward pass), false for a value.
    pub in_backward: bool,
}

impl fmt::Display for NonFinite {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let what = if self.in_backward { "adjoint" } else { "value" };
        write!(
            f,
            "non-finite {what} at element {} of node {} (op `{}`)",
            self.element, self.node, self.op
        )
    }
}

/// Buffers reused across evaluations: arrays keyed by length, and the
/// buffers custom ops fill with saved data (of a length they decide).
#[derive(Default)]
struct Pool<T> {
    free: HashMap<usize, Vec<Vec<T>>>,
    spare: Vec<Vec<T>>,
}

impl<T: Scalar> Pool<T> {
    /// A buffer of length `len` with unspecified (stale) contents.
    fn stale(&mut self, len: usize) -> Vec<T> {
        let reused = self.free.get_mut(&len).and_then(Vec::pop);
        reused.unwrap_or_else(|| vec![T::zero(); len])
    }
    fn zeroed(&mut self, len: usize) -> Vec<T> {
        let mut v = self.stale(len);
        v.fill(T::zero());
        v
    }
    fn give(&mut self, v: Vec<T>) {
        if v.capacity() > 0 {
            self.free.entry(v.len()).or_default().push(v);
        }
    }
}

#[derive(Default)]
struct Inner<T> {
    nodes: Vec<Node<T>>,
    /// The input ids of all nodes, concatenated.
    inputs: Vec<usize>,
    /// Adjoints after the last reverse pass (empty for nodes without a gradient).
    adj: Vec<Vec<T>>,
    pool: Pool<T>,
    guard: bool,
    non_finite: Option<NonFinite>,
}

/// The flat index of the first NaN or infinity in `data`.
fn first_bad<T: Scalar>(data: &[T]) -> Option<usize> {
    data.iter().position(|v| !v.all_finite())
}

impl<T: Scalar> Inner<T> {
    /// Appends `node`, checking its value when the guard is on.
    fn push<'t>(&mut self, tape: &'t Tape<T>, node: Node<T>) -> Var<'t, T> {
        let id = self.nodes.len();
        self.nodes.push(node);
        self.guard_check(id, false, |inner| first_bad(&inner.nodes[id].value));
        Var { tape, id }
    }

    /// With the guard on and nothing reported yet, blames node `i` for the
    /// element `find` reports (a value, or an adjoint `in_backward`).
    fn guard_check(&mut self, i: usize, in_backward: bool, find: impl Fn(&Self) -> Option<usize>) {
        if self.guard
            && self.non_finite.is_none()
            && let Some(element) = find(self)
        {
            self.non_finite = Some(NonFinite {
                node: i,
                op: self.nodes[i].name(),
                element,
                in_backward,
            });
        }
    }

    /// Adds node `i`'s contribution `gᵀ ∂node/∂input` to each input's adjoint.
    /// Built-in ops accumulate straight into the adjoints; an input that
    /// repeats, and every input of a custom op (whose backward may accumulate
    /// in several steps), gets a zeroed buffer that is added afterwards.
    fn backward_node(&mut self, i: usize) {
        let Inner {
            nodes,
            inputs,
            adj,
            pool,
            ..
        } = self;
        let node = &nodes[i];
        let Some(rule) = node.op.rule() else { return };
        let ids = &inputs[node.inputs.clone()];
        let fused = matches!(node.op, Op::Custom(_));
        let direct = |k: usize| !fused && !ids[..k].contains(&ids[k]);
        let mut bufs: Vec<Option<Vec<T>>> = (0..ids.len())
            .map(|k| {
                let x = &nodes[ids[k]];
                x.needs_grad.then(|| match direct(k) {
                    true => std::mem::take(&mut adj[ids[k]]),
                    false => pool.zeroed(x.value.len()),
                })
            })
            .collect();
        let views: Vec<View<'_, T>> = ids.iter().map(|&j| nodes[j].view()).collect();
        let mut slots: Vec<Option<&mut [T]>> = bufs.iter_mut().map(|b| b.as_deref_mut()).collect();
        rule.backward(&views, &node.value, &node.saved, &adj[i], &mut slots);
        for (k, buf) in bufs.into_iter().enumerate() {
            match buf {
                Some(b) if direct(k) => adj[ids[k]] = b,
                Some(b) => {
                    add_into(&mut adj[ids[k]], &b);
                    pool.give(b);
                }
                None => {}
            }
        }
    }
}

/// A reverse-mode tape over scalars `T` (see [`Scalar`]).
///
/// ```
/// use autodiff::Tape;
/// let tape = Tape::<f64>::new();
/// let x = tape.var(3, 1, &[1.0, 2.0, 3.0]);
/// let y = (x * x).sum(); // Σ x²
/// tape.backward(y);
/// assert_eq!(tape.grad(x), vec![2.0, 4.0, 6.0]);
/// ```
#[derive(Default)]
pub struct Tape<T: Scalar = f64> {
    inner: RefCell<Inner<T>>,
}

impl<T: Scalar> Tape<T> {
    pub fn new() -> Self {
        Self::default()
    }

    /// Removes all nodes, keeping their buffers for the next evaluation.
    /// Invalidates every [`Var`] of this tape (the borrow checker enforces it).
    pub fn clear(&mut self) {
        let inner = self.inner.get_mut();
        for node in inner.nodes.drain(..) {
            inner.pool.give(node.value);
            let mut saved = node.saved;
            match node.op {
                Op::Custom(_) => {
                    saved.clear();
                    inner.pool.spare.push(saved);
                }
                _ => inner.pool.give(saved),
            }
        }
        inner.adj.drain(..).for_each(|a| inner.pool.give(a));
        inner.inputs.clear();
        inner.non_finite = None;
    }

    /// Turns the finite-value guard on or off. When on, every op checks its
    /// output (and, in [`Tape::backward`], every adjoint) and the first
    /// non-finite element is reported by [`Tape::first_non_finite`].
    pub fn set_finite_guard(&self, on: bool) {
        self.inner.borrow_mut().guard = on;
    }

    /// The first non-finite value or adjoint seen since the last clear (guard on).
    pub fn first_non_finite(&self) -> Option<NonFinite> {
        self.inner.borrow().non_finite.clone()
    }

    /// Number of nodes on the tape.
    pub fn len(&self) -> usize {
        self.inner.borrow().nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// An input variable (differentiated) of shape `rows × cols`, row-major data.
    pub fn var(&self, rows: usize, cols: usize, data: &[T]) -> Var<'_, T> {
        self.leaf("input", rows, cols, data.iter().copied())
    }

    /// A constant (not differentiated) of shape `rows × cols`, row-major data.
    pub fn constant(&self, rows: usize, cols: usize, data: &[T]) -> Var<'_, T> {
        self.leaf("constant", rows, cols, data.iter().copied())
    }

    /// A constant from `f64` data (converted to `T`).
    pub fn constant_f64(&self, rows: usize, cols: usize, data: &[f64]) -> Var<'_, T> {
        self.leaf("constant_f64", rows, cols, data.iter().map(|&d| T::cst(d)))
    }

    /// A `1 × 1` constant.
    pub fn scalar(&self, x: f64) -> Var<'_, T> {
        self.constant_f64(1, 1, &[x])
    }

    /// A leaf; `name` (`input` when differentiated) is for the length check.
    fn leaf(
        &self,
        name: &str,
        rows: usize,
        cols: usize,
        data: impl ExactSizeIterator<Item = T>,
    ) -> Var<'_, T> {
        let len = data.len();
        assert!(
            rows * cols == len,
            "{name}: shape {rows}x{cols} needs {} values, got {len}",
            rows * cols
        );
        let mut inner = self.inner.borrow_mut();
        let mut value = inner.pool.stale(len);
        value.iter_mut().zip(data).for_each(|(v, d)| *v = d);
        let at = inner.inputs.len();
        let node = Node {
            rows,
            cols,
            value,
            saved: Vec::new(),
            op: Op::Leaf,
            inputs: at..at,
            needs_grad: name == "input",
        };
        inner.push(self, node)
    }

    /// Appends the node `op(inputs)`, evaluated now.
    pub(crate) fn record<'t>(&'t self, op: Op<T>, inputs: &[Var<'t, T>]) -> Var<'t, T> {
        let rule = op.rule().expect("a recorded op has rules");
        assert!(
            inputs.iter().all(|v| std::ptr::eq(v.tape, self)),
            "{}: variables from different tapes",
            rule.name()
        );
        let shapes: Vec<(usize, usize)> = inputs.iter().map(Var::shape).collect();
        let (rows, cols) = rule.output_shape(&shapes);
        let mut guard = self.inner.borrow_mut();
        let inner = &mut *guard;
        let needs_grad = inputs.iter().any(|v| inner.nodes[v.id].needs_grad);
        let mut value = inner.pool.stale(rows * cols);
        // An elementwise function keeps its derivative, one per element.
        let mut saved = match &op {
            Op::Unary(_) if needs_grad => inner.pool.stale(rows * cols),
            Op::Custom(_) => inner.pool.spare.pop().unwrap_or_default(),
            _ => Vec::new(),
        };
        let views: Vec<View<'_, T>> = inputs.iter().map(|v| inner.nodes[v.id].view()).collect();
        rule.forward(&views, &mut value, &mut saved);
        let at = inner.inputs.len();
        inner.inputs.extend(inputs.iter().map(|v| v.id));
        let node = Node {
            rows,
            cols,
            value,
            saved,
            op,
            inputs: at..inner.inputs.len(),
            needs_grad,
        };
        inner.push(self, node)
    }

    /// Reverse pass from the `1 × 1` node `y` (seed 1).
    pub fn backward(&self, y: Var<'_, T>) {
        let (r, c) = y.shape();
        assert!(
            r * c == 1,
            "backward: output must be 1x1, got {r}x{c}; use backward_with"
        );
        self.backward_with(y, &[T::one()]);
    }

    /// Reverse pass from node `y` with adjoint seed `seed` (same length as `y`):
    /// afterwards [`Tape::grad`] gives `seedᵀ ∂y/∂x` for every node `x`.
    pub fn backward_with(&self, y: Var<'_, T>, seed: &[T]) {
        assert!(
            std::ptr::eq(y.tape, self),
            "backward: variable from another tape"
        );
        let mut guard = self.inner.borrow_mut();
        let inner = &mut *guard;
        let len = inner.nodes[y.id].value.len();
        assert!(
            seed.len() == len,
            "backward_with: seed has {} values, output has {len}",
            seed.len()
        );
        inner.adj.drain(..).for_each(|a| inner.pool.give(a));
        for i in 0..=y.id {
            let node = &inner.nodes[i];
            let buf = match node.needs_grad {
                true => inner.pool.zeroed(node.value.len()),
                false => Vec::new(),
            };
            inner.adj.push(buf);
        }
        if !inner.nodes[y.id].needs_grad {
            return;
        }
        inner.adj[y.id].copy_from_slice(seed);
        for i in (0..=y.id).rev() {
            if !inner.nodes[i].needs_grad {
                continue;
            }
            inner.backward_node(i);
            // blame the op whose backward first wrote a non-finite adjoint
            inner.guard_check(i, true, |inner| {
                let ids = &inner.inputs[inner.nodes[i].inputs.clone()];
                ids.iter().find_map(|&j| first_bad(&inner.adj[j]))
            });
        }
    }

    /// The adjoint of `x` after the last [`Tape::backward`] (zeros if `x` does
    /// not influence the output or was created after it).
    pub fn grad(&self, x: Var<'_, T>) -> Vec<T> {
        let mut out = vec![T::zero(); x.len()];
        self.grad_into(x, &mut out);
        out
    }

    /// Writes the adjoint of `x` into `out`.
    pub fn grad_into(&self, x: Var<'_, T>, out: &mut [T]) {
        let inner = self.inner.borrow();
        let len = inner.nodes[x.id].value.len();
        assert!(
            out.len() == len,
            "grad_into: buffer has {} values, node has {len}",
            out.len()
        );
        match inner.adj.get(x.id) {
            Some(a) if !a.is_empty() => out.copy_from_slice(a),
            _ => out.fill(T::zero()),
        }
    }

    pub(crate) fn node(&self, id: usize) -> Ref<'_, Node<T>> {
        Ref::map(self.inner.borrow(), |inner| &inner.nodes[id])
    }
}
