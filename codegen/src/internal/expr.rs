//! The in-house expression graph.
//!
//! An arena of [`Node`]s addressed by [`Id`] (`u32`), with hash-consing: children are
//! created before their parents, and structurally equal subtrees share one id, so common
//! subexpressions are shared by construction (egg's `RecExpr` + memo idea).
//!
//! The graph offers the operations the derivation needs:
//! - smart constructors that simplify ([`Graph::add`], [`Graph::mul`], [`Graph::pow`], …);
//! - differentiation memoised per (node, variable) ([`Graph::diff`]) and the total time
//!   derivative by the chain rule ([`Graph::time_derivative`]);
//! - expansion into a sparse polynomial with optional truncation by degree
//!   ([`Graph::expand`], [`Poly`]);
//! - evaluation at numeric values, the interpreter ([`Graph::eval`]).
//!
//! # Simplification and float policy
//! Rules only ever make an expression cheaper. They use identities valid over the reals
//! with finite inputs: `x·0 = 0`, `x·1 = x`, `x + 0 = x`, `x^0 = 1`, `(x^m)^n = x^(mn)`
//! for integers, `c₁x + c₂x = (c₁+c₂)x`, `x^a·x^b = x^(a+b)`. Constants are folded and go
//! to the front of products and sums. There is no general commutativity or associativity
//! search beyond the canonical sorting of the operands of one n-ary node. `-0.0` is
//! normalised to `0.0`; a NaN constant is never created by a rule from finite constants.

use std::collections::btree_map::Entry;
use std::collections::{BTreeMap, HashMap};
use std::fmt;

/// Index of a node in a [`Graph`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Id(pub u32);

impl Id {
    /// Position in the arena.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// Index of a symbol (an input variable) in a [`Graph`].
pub type Sym = u32;

/// One node of the graph. Operands of `Add` and `Mul` are sorted, at least two, and a
/// constant operand (at most one) comes first.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Node {
    /// A finite constant, stored by its bits (never `-0.0`).
    Const(u64),
    /// An input variable.
    Sym(Sym),
    /// Sum of the operands.
    Add(Box<[Id]>),
    /// Product of the operands.
    Mul(Box<[Id]>),
    /// Integer power, exponent not 0 or 1.
    Pow(Id, i32),
    /// Sine.
    Sin(Id),
    /// Cosine.
    Cos(Id),
}

/// An error of an operation that needs a polynomial.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NotPolynomial {
    /// The offending node, printed.
    pub node: String,
}

impl fmt::Display for NotPolynomial {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "expression is not a polynomial: {}", self.node)
    }
}

impl std::error::Error for NotPolynomial {}

/// A monomial: `(symbol, exponent)` pairs sorted by symbol, exponents ≥ 1.
pub type Monomial = Vec<(Sym, u32)>;

/// A sparse polynomial with `f64` coefficients, deterministic (ordered) iteration.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Poly {
    /// Monomial → coefficient (no zero coefficients are stored).
    pub terms: BTreeMap<Monomial, f64>,
}

impl Poly {
    /// The zero polynomial.
    pub fn zero() -> Self {
        Poly::default()
    }

    /// A constant polynomial.
    pub fn constant(c: f64) -> Self {
        let mut p = Poly::zero();
        p.add_term(Vec::new(), c);
        p
    }

    /// Add `c · m` in place.
    pub fn add_term(&mut self, m: Monomial, c: f64) {
        if c == 0.0 {
            return;
        }
        match self.terms.entry(m) {
            Entry::Occupied(mut o) => {
                *o.get_mut() += c;
                if *o.get() == 0.0 {
                    // Keep the invariant "no zero coefficients" (exact cancellation).
                    o.remove();
                }
            }
            Entry::Vacant(v) => {
                v.insert(c);
            }
        }
    }

    /// `self += c · other`.
    pub fn add_scaled(&mut self, other: &Poly, c: f64) {
        for (m, v) in &other.terms {
            self.add_term(m.clone(), c * v);
        }
    }

    /// Product, dropping every monomial whose degree (by `trunc`) exceeds the limit.
    pub fn mul_truncated(&self, other: &Poly, trunc: &Truncation) -> Poly {
        let mut out = Poly::zero();
        for (ma, ca) in &self.terms {
            let da = trunc.degree(ma);
            if trunc.exceeds(da) {
                continue;
            }
            for (mb, cb) in &other.terms {
                let db = trunc.degree(mb);
                if trunc.exceeds(da + db) {
                    continue;
                }
                out.add_term(monomial_mul(ma, mb), ca * cb);
            }
        }
        out
    }

    /// Drop the monomials whose degree exceeds the truncation.
    pub fn truncate(&mut self, trunc: &Truncation) {
        self.terms.retain(|m, _| !trunc.exceeds(trunc.degree(m)));
    }

    /// Partial derivative with respect to `s`.
    pub fn diff(&self, s: Sym) -> Poly {
        let mut out = Poly::zero();
        for (m, c) in &self.terms {
            if let Some(pos) = m.iter().position(|&(v, _)| v == s) {
                let e = m[pos].1;
                let mut dm = m.clone();
                if e == 1 {
                    dm.remove(pos);
                } else {
                    dm[pos].1 = e - 1;
                }
                out.add_term(dm, c * f64::from(e));
            }
        }
        out
    }

    /// Value at `values[sym]`.
    pub fn eval(&self, values: &[f64]) -> f64 {
        self.terms
            .iter()
            .map(|(m, c)| {
                c * m
                    .iter()
                    .map(|&(s, e)| values[s as usize].powi(e as i32))
                    .product::<f64>()
            })
            .sum()
    }

    /// True when no monomial contains any of the symbols for which `pred` holds.
    pub fn is_free_of(&self, pred: impl Fn(Sym) -> bool) -> bool {
        self.terms.keys().all(|m| m.iter().all(|&(s, _)| !pred(s)))
    }
}

/// Product of two monomials.
pub fn monomial_mul(a: &[(Sym, u32)], b: &[(Sym, u32)]) -> Monomial {
    let mut out = Vec::with_capacity(a.len() + b.len());
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        match a[i].0.cmp(&b[j].0) {
            std::cmp::Ordering::Less => {
                out.push(a[i]);
                i += 1;
            }
            std::cmp::Ordering::Greater => {
                out.push(b[j]);
                j += 1;
            }
            std::cmp::Ordering::Equal => {
                out.push((a[i].0, a[i].1 + b[j].1));
                i += 1;
                j += 1;
            }
        }
    }
    out.extend_from_slice(&a[i..]);
    out.extend_from_slice(&b[j..]);
    out
}

/// Truncation by degree: each symbol has a weight (0 or more); monomials whose total
/// weight exceeds `max_degree` are dropped. `max_degree = None` keeps everything.
#[derive(Clone, Debug, Default)]
pub struct Truncation {
    /// Weight per symbol (missing entries weigh 0).
    pub weight: Vec<u32>,
    /// Largest kept degree.
    pub max_degree: Option<u32>,
}

impl Truncation {
    /// No truncation.
    pub fn none() -> Self {
        Truncation::default()
    }

    /// Weighted degree of a monomial.
    pub fn degree(&self, m: &[(Sym, u32)]) -> u32 {
        m.iter()
            .map(|&(s, e)| self.weight.get(s as usize).copied().unwrap_or(0) * e)
            .sum()
    }

    fn exceeds(&self, d: u32) -> bool {
        self.max_degree.is_some_and(|max| d > max)
    }
}

/// The expression arena.
#[derive(Default)]
pub struct Graph {
    nodes: Vec<Node>,
    memo: HashMap<Node, Id>,
    diff_memo: HashMap<(Id, Sym), Id>,
    names: Vec<String>,
    sym_ids: Vec<Id>,
}

fn canonical_bits(c: f64) -> u64 {
    if c == 0.0 {
        0.0f64.to_bits()
    } else {
        c.to_bits()
    }
}

impl Graph {
    /// An empty graph.
    pub fn new() -> Self {
        Graph::default()
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True when the graph has no nodes.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The node behind an id.
    pub fn node(&self, id: Id) -> &Node {
        &self.nodes[id.index()]
    }

    /// Number of symbols.
    pub fn symbol_count(&self) -> usize {
        self.names.len()
    }

    /// Name of a symbol.
    pub fn symbol_name(&self, s: Sym) -> &str {
        &self.names[s as usize]
    }

    /// The node of symbol `s`.
    pub fn symbol_node(&self, s: Sym) -> Id {
        self.sym_ids[s as usize]
    }

    fn intern(&mut self, n: Node) -> Id {
        if let Some(&id) = self.memo.get(&n) {
            return id;
        }
        let id = Id(u32::try_from(self.nodes.len()).expect("expression graph exceeds u32 ids"));
        self.nodes.push(n.clone());
        self.memo.insert(n, id);
        id
    }

    /// A new symbol (input variable) named `name`; returns its index.
    pub fn new_symbol(&mut self, name: &str) -> Sym {
        let s = u32::try_from(self.names.len()).expect("too many symbols");
        self.names.push(name.to_string());
        let id = self.intern(Node::Sym(s));
        self.sym_ids.push(id);
        s
    }

    /// The node of a constant.
    pub fn constant(&mut self, c: f64) -> Id {
        assert!(c.is_finite(), "non-finite constant {c} in expression graph");
        self.intern(Node::Const(canonical_bits(c)))
    }

    /// The value of a constant node.
    pub fn as_const(&self, id: Id) -> Option<f64> {
        match self.node(id) {
            Node::Const(b) => Some(f64::from_bits(*b)),
            _ => None,
        }
    }

    /// `(coefficient, rest)` of a term: `c·x·y` → `(c, x·y)`; `x` → `(1, x)`.
    fn split_coefficient(&mut self, id: Id) -> (f64, Option<Id>) {
        match self.node(id).clone() {
            Node::Const(b) => (f64::from_bits(b), None),
            Node::Mul(ch) => {
                if let Some(c) = self.as_const(ch[0]) {
                    let rest: Vec<Id> = ch[1..].to_vec();
                    let r = if rest.len() == 1 {
                        rest[0]
                    } else {
                        self.intern(Node::Mul(rest.into_boxed_slice()))
                    };
                    (c, Some(r))
                } else {
                    (1.0, Some(id))
                }
            }
            _ => (1.0, Some(id)),
        }
    }

    /// Sum, flattened, with like terms combined and constants folded.
    pub fn add(&mut self, terms: impl IntoIterator<Item = Id>) -> Id {
        let mut constant = 0.0;
        let mut coef: BTreeMap<Id, f64> = BTreeMap::new();
        let mut stack: Vec<Id> = terms.into_iter().collect();
        stack.reverse();
        while let Some(t) = stack.pop() {
            if let Node::Add(ch) = self.node(t) {
                let ch = ch.clone();
                stack.extend(ch.iter().rev());
                continue;
            }
            match self.split_coefficient(t) {
                (c, None) => constant += c,
                (c, Some(r)) => *coef.entry(r).or_insert(0.0) += c,
            }
        }
        let mut ops: Vec<Id> = Vec::new();
        for (r, c) in coef {
            if c == 0.0 {
                continue;
            }
            ops.push(if c == 1.0 {
                r
            } else {
                let k = self.constant(c);
                self.mul([k, r])
            });
        }
        ops.sort();
        if constant != 0.0 {
            ops.insert(0, self.constant(constant));
        }
        match ops.len() {
            0 => self.constant(0.0),
            1 => ops[0],
            _ => self.intern(Node::Add(ops.into_boxed_slice())),
        }
    }

    /// Product, flattened, with powers of equal bases combined and constants folded.
    pub fn mul(&mut self, factors: impl IntoIterator<Item = Id>) -> Id {
        let mut constant = 1.0;
        let mut powers: BTreeMap<Id, i32> = BTreeMap::new();
        let mut stack: Vec<Id> = factors.into_iter().collect();
        while let Some(f) = stack.pop() {
            match self.node(f).clone() {
                Node::Const(b) => constant *= f64::from_bits(b),
                Node::Mul(ch) => stack.extend(ch.iter()),
                Node::Pow(base, e) => *powers.entry(base).or_insert(0) += e,
                _ => *powers.entry(f).or_insert(0) += 1,
            }
        }
        if constant == 0.0 {
            return self.constant(0.0);
        }
        let mut ops: Vec<Id> = Vec::new();
        for (base, e) in powers {
            if e != 0 {
                ops.push(self.pow(base, e));
            }
        }
        ops.sort();
        if constant != 1.0 || ops.is_empty() {
            ops.insert(0, self.constant(constant));
        }
        match ops.len() {
            1 => ops[0],
            _ => self.intern(Node::Mul(ops.into_boxed_slice())),
        }
    }

    /// Integer power.
    pub fn pow(&mut self, x: Id, n: i32) -> Id {
        if n == 0 {
            return self.constant(1.0);
        }
        if n == 1 {
            return x;
        }
        match self.node(x).clone() {
            Node::Const(b) => {
                let v = f64::from_bits(b).powi(n);
                if v.is_finite() {
                    self.constant(v)
                } else {
                    self.intern(Node::Pow(x, n))
                }
            }
            Node::Pow(base, m) => self.pow(base, m * n),
            _ => self.intern(Node::Pow(x, n)),
        }
    }

    /// `-x`.
    pub fn neg(&mut self, x: Id) -> Id {
        let m1 = self.constant(-1.0);
        self.mul([m1, x])
    }

    /// `a - b`.
    pub fn sub(&mut self, a: Id, b: Id) -> Id {
        let nb = self.neg(b);
        self.add([a, nb])
    }

    /// `a / b`.
    pub fn div(&mut self, a: Id, b: Id) -> Id {
        let ib = self.pow(b, -1);
        self.mul([a, ib])
    }

    /// `c · x`.
    pub fn scale(&mut self, c: f64, x: Id) -> Id {
        let k = self.constant(c);
        self.mul([k, x])
    }

    /// `sin x`.
    pub fn sin(&mut self, x: Id) -> Id {
        match self.as_const(x) {
            Some(c) => self.constant(c.sin()),
            None => self.intern(Node::Sin(x)),
        }
    }

    /// `cos x`.
    pub fn cos(&mut self, x: Id) -> Id {
        match self.as_const(x) {
            Some(c) => self.constant(c.cos()),
            None => self.intern(Node::Cos(x)),
        }
    }

    /// ∂e/∂s, memoised per (node, symbol).
    pub fn diff(&mut self, e: Id, s: Sym) -> Id {
        if let Some(&d) = self.diff_memo.get(&(e, s)) {
            return d;
        }
        let d = match self.node(e).clone() {
            Node::Const(_) => self.constant(0.0),
            Node::Sym(v) => self.constant(if v == s { 1.0 } else { 0.0 }),
            Node::Add(ch) => {
                let ds: Vec<Id> = ch.iter().map(|&c| self.diff(c, s)).collect();
                self.add(ds)
            }
            Node::Mul(ch) => {
                let mut terms = Vec::new();
                for i in 0..ch.len() {
                    let di = self.diff(ch[i], s);
                    if self.as_const(di) == Some(0.0) {
                        continue;
                    }
                    let mut fs: Vec<Id> = ch
                        .iter()
                        .enumerate()
                        .filter(|&(j, _)| j != i)
                        .map(|(_, &c)| c)
                        .collect();
                    fs.push(di);
                    terms.push(self.mul(fs));
                }
                self.add(terms)
            }
            Node::Pow(x, n) => {
                let dx = self.diff(x, s);
                if self.as_const(dx) == Some(0.0) {
                    self.constant(0.0)
                } else {
                    let k = self.constant(f64::from(n));
                    let p = self.pow(x, n - 1);
                    self.mul([k, p, dx])
                }
            }
            Node::Sin(x) => {
                let dx = self.diff(x, s);
                let c = self.cos(x);
                self.mul([c, dx])
            }
            Node::Cos(x) => {
                let dx = self.diff(x, s);
                let sn = self.sin(x);
                let m = self.neg(sn);
                self.mul([m, dx])
            }
        };
        self.diff_memo.insert((e, s), d);
        d
    }

    /// The symbols that `e` depends on, ascending.
    pub fn free_symbols(&self, e: Id) -> Vec<Sym> {
        let mut seen = vec![false; e.index() + 1];
        let mut out = Vec::new();
        let mut stack = vec![e];
        while let Some(n) = stack.pop() {
            if seen[n.index()] {
                continue;
            }
            seen[n.index()] = true;
            match self.node(n) {
                Node::Const(_) => {}
                Node::Sym(s) => out.push(*s),
                Node::Add(ch) | Node::Mul(ch) => stack.extend(ch.iter()),
                Node::Pow(x, _) | Node::Sin(x) | Node::Cos(x) => stack.push(*x),
            }
        }
        out.sort_unstable();
        out
    }

    /// Total time derivative by the chain rule: Σ_s ∂e/∂s · ṡ for each `(s, ṡ)` in `rates`;
    /// symbols not listed are constant in time.
    pub fn time_derivative(&mut self, e: Id, rates: &[(Sym, Id)]) -> Id {
        let free = self.free_symbols(e);
        let mut terms = Vec::new();
        for &(s, rate) in rates {
            if free.binary_search(&s).is_err() {
                continue;
            }
            let d = self.diff(e, s);
            terms.push(self.mul([d, rate]));
        }
        self.add(terms)
    }

    /// Expand `e` into a polynomial, truncating every intermediate product by `trunc`.
    ///
    /// # Errors
    /// [`NotPolynomial`] when `e` contains a negative power or a trigonometric function.
    pub fn expand(&self, e: Id, trunc: &Truncation) -> Result<Poly, NotPolynomial> {
        let mut memo: HashMap<Id, Poly> = HashMap::new();
        self.expand_memo(e, trunc, &mut memo)
    }

    /// Expand several expressions sharing one memo (subtrees expanded once).
    ///
    /// # Errors
    /// As [`Graph::expand`].
    pub fn expand_all(&self, es: &[Id], trunc: &Truncation) -> Result<Vec<Poly>, NotPolynomial> {
        let mut memo: HashMap<Id, Poly> = HashMap::new();
        es.iter()
            .map(|&e| self.expand_memo(e, trunc, &mut memo))
            .collect()
    }

    fn expand_memo(
        &self,
        e: Id,
        trunc: &Truncation,
        memo: &mut HashMap<Id, Poly>,
    ) -> Result<Poly, NotPolynomial> {
        if let Some(p) = memo.get(&e) {
            return Ok(p.clone());
        }
        let p = match self.node(e) {
            Node::Const(b) => Poly::constant(f64::from_bits(*b)),
            Node::Sym(s) => {
                let mut p = Poly::zero();
                p.add_term(vec![(*s, 1)], 1.0);
                p.truncate(trunc);
                p
            }
            Node::Add(ch) => {
                let mut p = Poly::zero();
                for &c in ch.iter() {
                    let pc = self.expand_memo(c, trunc, memo)?;
                    p.add_scaled(&pc, 1.0);
                }
                p
            }
            Node::Mul(ch) => {
                let mut p = Poly::constant(1.0);
                for &c in ch.iter() {
                    let pc = self.expand_memo(c, trunc, memo)?;
                    p = p.mul_truncated(&pc, trunc);
                    if p.terms.is_empty() {
                        break;
                    }
                }
                p
            }
            Node::Pow(x, n) if *n > 0 => {
                let px = self.expand_memo(*x, trunc, memo)?;
                let mut p = Poly::constant(1.0);
                for _ in 0..*n {
                    p = p.mul_truncated(&px, trunc);
                }
                p
            }
            Node::Pow(..) | Node::Sin(_) | Node::Cos(_) => {
                return Err(NotPolynomial {
                    node: self.display(e),
                });
            }
        };
        memo.insert(e, p.clone());
        Ok(p)
    }

    /// The expression of a polynomial (sum of `c · Π s^e`).
    pub fn from_poly(&mut self, p: &Poly) -> Id {
        let mut terms = Vec::with_capacity(p.terms.len());
        for (m, &c) in &p.terms {
            let mut fs = vec![self.constant(c)];
            for &(s, e) in m {
                let x = self.sym_ids[s as usize];
                fs.push(self.pow(x, e as i32));
            }
            terms.push(self.mul(fs));
        }
        self.add(terms)
    }

    /// The expression of a polynomial in nested (greedy Horner) form: the symbol that
    /// occurs in the most terms is factored out, `p = s·p₁ + p₀`, recursively. This keeps
    /// the multiplications of the emitted code near one per term, and the hash-consing
    /// shares every identical sub-polynomial across outputs. Ties go to the lowest
    /// symbol, so the result is deterministic.
    pub fn from_poly_horner(&mut self, p: &Poly) -> Id {
        let terms: Vec<(Monomial, f64)> = p.terms.iter().map(|(m, c)| (m.clone(), *c)).collect();
        self.horner(terms)
    }

    fn horner(&mut self, terms: Vec<(Monomial, f64)>) -> Id {
        if terms.len() <= 1 {
            let Some((m, c)) = terms.into_iter().next() else {
                return self.constant(0.0);
            };
            let mut fs = vec![self.constant(c)];
            for &(s, e) in &m {
                let x = self.sym_ids[s as usize];
                fs.push(self.pow(x, e as i32));
            }
            return self.mul(fs);
        }
        let mut counts: BTreeMap<Sym, usize> = BTreeMap::new();
        for (m, _) in &terms {
            for &(s, _) in m {
                *counts.entry(s).or_insert(0) += 1;
            }
        }
        // Most frequent symbol; ties to the lowest id (BTreeMap order, strict >).
        let mut best: Option<(Sym, usize)> = None;
        for (&s, &c) in &counts {
            if best.is_none_or(|(_, bc)| c > bc) {
                best = Some((s, c));
            }
        }
        match best {
            Some((s, c)) if c >= 2 => {
                let mut with = Vec::new();
                let mut without = Vec::new();
                for (mut m, c) in terms {
                    if let Some(pos) = m.iter().position(|&(v, _)| v == s) {
                        if m[pos].1 == 1 {
                            m.remove(pos);
                        } else {
                            m[pos].1 -= 1;
                        }
                        with.push((m, c));
                    } else {
                        without.push((m, c));
                    }
                }
                let inner = self.horner(with);
                let x = self.sym_ids[s as usize];
                let prod = self.mul_unflattened(x, inner);
                let rest = self.horner(without);
                self.add([prod, rest])
            }
            _ => {
                let ts: Vec<Id> = terms.into_iter().map(|t| self.horner(vec![t])).collect();
                self.add(ts)
            }
        }
    }

    /// `x · e` keeping `e` as one operand when it is a sum (no distribution) and merging
    /// it only when it is a product.
    fn mul_unflattened(&mut self, x: Id, e: Id) -> Id {
        self.mul([x, e])
    }

    /// The interpreter: values of `roots` with `values[s]` for each symbol `s`.
    /// Every reachable node is evaluated once, children before parents.
    pub fn eval(&self, roots: &[Id], values: &[f64]) -> Vec<f64> {
        let Some(max) = roots.iter().max() else {
            return Vec::new();
        };
        let mut reach = vec![false; max.index() + 1];
        let mut stack: Vec<Id> = roots.to_vec();
        while let Some(n) = stack.pop() {
            if reach[n.index()] {
                continue;
            }
            reach[n.index()] = true;
            match self.node(n) {
                Node::Add(ch) | Node::Mul(ch) => stack.extend(ch.iter()),
                Node::Pow(x, _) | Node::Sin(x) | Node::Cos(x) => stack.push(*x),
                _ => {}
            }
        }
        let mut val = vec![0.0; reach.len()];
        for i in 0..reach.len() {
            if !reach[i] {
                continue;
            }
            val[i] = match &self.nodes[i] {
                Node::Const(b) => f64::from_bits(*b),
                Node::Sym(s) => values[*s as usize],
                Node::Add(ch) => ch.iter().map(|c| val[c.index()]).sum(),
                Node::Mul(ch) => ch.iter().map(|c| val[c.index()]).product(),
                Node::Pow(x, n) => val[x.index()].powi(*n),
                Node::Sin(x) => val[x.index()].sin(),
                Node::Cos(x) => val[x.index()].cos(),
            };
        }
        roots.iter().map(|r| val[r.index()]).collect()
    }

    /// A readable rendering (for messages and tests).
    pub fn display(&self, e: Id) -> String {
        match self.node(e) {
            Node::Const(b) => format!("{}", f64::from_bits(*b)),
            Node::Sym(s) => self.names[*s as usize].clone(),
            Node::Add(ch) => {
                let parts: Vec<String> = ch.iter().map(|&c| self.display(c)).collect();
                format!("({})", parts.join(" + "))
            }
            Node::Mul(ch) => {
                let parts: Vec<String> = ch.iter().map(|&c| self.display(c)).collect();
                parts.join("*")
            }
            Node::Pow(x, n) => format!("{}^{}", self.display(*x), n),
            Node::Sin(x) => format!("sin({})", self.display(*x)),
            Node::Cos(x) => format!("cos({})", self.display(*x)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setup() -> (Graph, Id, Id, Sym, Sym) {
        let mut g = Graph::new();
        let sx = g.new_symbol("x");
        let sy = g.new_symbol("y");
        let x = g.symbol_node(sx);
        let y = g.symbol_node(sy);
        (g, x, y, sx, sy)
    }

    #[test]
    fn hash_consing_shares_equal_subtrees() {
        let (mut g, x, y, _, _) = setup();
        let a = g.mul([x, y]);
        let b = g.mul([y, x]);
        assert_eq!(a, b);
        let n = g.len();
        let _ = g.mul([x, y]);
        assert_eq!(g.len(), n);
    }

    #[test]
    fn add_folds_constants_and_zero() {
        let (mut g, x, _, _, _) = setup();
        let c2 = g.constant(2.0);
        let c3 = g.constant(3.0);
        let z = g.constant(0.0);
        assert_eq!(g.add([c2, c3]), g.constant(5.0));
        assert_eq!(g.add([x, z]), x);
        assert_eq!(g.add(std::iter::empty()), g.constant(0.0));
    }

    #[test]
    fn add_combines_like_terms_and_cancels() {
        let (mut g, x, _, _, _) = setup();
        let tx = g.scale(2.0, x);
        let s = g.add([x, tx]);
        assert_eq!(s, g.scale(3.0, x));
        let nx = g.neg(x);
        assert_eq!(g.add([x, nx]), g.constant(0.0));
    }

    #[test]
    fn add_flattens_nested_sums() {
        let (mut g, x, y, _, _) = setup();
        let a = g.add([x, y]);
        let c = g.constant(1.0);
        let b = g.add([a, c]);
        match g.node(b) {
            Node::Add(ch) => {
                assert_eq!(ch.len(), 3);
                assert_eq!(g.as_const(ch[0]), Some(1.0), "constant goes first");
            }
            n => panic!("expected Add, got {n:?}"),
        }
    }

    #[test]
    fn mul_by_zero_and_one() {
        let (mut g, x, y, _, _) = setup();
        let z = g.constant(0.0);
        let o = g.constant(1.0);
        assert_eq!(g.mul([x, y, z]), z);
        assert_eq!(g.mul([x, o]), x);
        assert_eq!(g.mul(std::iter::empty()), o);
    }

    #[test]
    fn mul_combines_powers() {
        let (mut g, x, _, _, _) = setup();
        let x2 = g.mul([x, x]);
        assert_eq!(x2, g.pow(x, 2));
        let x3 = g.mul([x2, x]);
        assert_eq!(x3, g.pow(x, 3));
        let inv = g.pow(x, -1);
        assert_eq!(g.mul([x, inv]), g.constant(1.0));
    }

    #[test]
    fn mul_folds_constants_to_the_front() {
        let (mut g, x, _, _, _) = setup();
        let c2 = g.constant(2.0);
        let c3 = g.constant(3.0);
        let p = g.mul([x, c2, c3]);
        match g.node(p) {
            Node::Mul(ch) => assert_eq!(g.as_const(ch[0]), Some(6.0)),
            n => panic!("expected Mul, got {n:?}"),
        }
    }

    #[test]
    fn pow_rules() {
        let (mut g, x, _, _, _) = setup();
        assert_eq!(g.pow(x, 0), g.constant(1.0));
        assert_eq!(g.pow(x, 1), x);
        let x2 = g.pow(x, 2);
        assert_eq!(g.pow(x2, 3), g.pow(x, 6));
        let c = g.constant(2.0);
        assert_eq!(g.pow(c, 3), g.constant(8.0));
    }

    #[test]
    fn negative_zero_is_normalised() {
        let mut g = Graph::new();
        assert_eq!(g.constant(-0.0), g.constant(0.0));
    }

    #[test]
    fn trig_folds_constants() {
        let mut g = Graph::new();
        let z = g.constant(0.0);
        assert_eq!(g.sin(z), g.constant(0.0));
        assert_eq!(g.cos(z), g.constant(1.0));
    }

    #[test]
    fn diff_product_power_and_trig() {
        let (mut g, x, y, sx, sy) = setup();
        // e = 3 x^2 y + sin(x y)
        let x2 = g.pow(x, 2);
        let a = g.mul([x2, y]);
        let a = g.scale(3.0, a);
        let xy = g.mul([x, y]);
        let s = g.sin(xy);
        let e = g.add([a, s]);
        let dx = g.diff(e, sx);
        let dy = g.diff(e, sy);
        let (xv, yv) = (0.7, -1.3);
        let vals = [xv, yv];
        let got = g.eval(&[dx, dy], &vals);
        let want_dx = 6.0 * xv * yv + yv * (xv * yv).cos();
        let want_dy = 3.0 * xv * xv + xv * (xv * yv).cos();
        assert!((got[0] - want_dx).abs() < 1e-14);
        assert!((got[1] - want_dy).abs() < 1e-14);
    }

    #[test]
    fn diff_is_memoised() {
        let (mut g, x, y, sx, _) = setup();
        let e = g.mul([x, y]);
        let d1 = g.diff(e, sx);
        let n = g.len();
        let d2 = g.diff(e, sx);
        assert_eq!(d1, d2);
        assert_eq!(g.len(), n);
        assert_eq!(d1, y);
    }

    #[test]
    fn time_derivative_uses_the_chain_rule() {
        let (mut g, x, _, sx, _) = setup();
        let sv = g.new_symbol("v");
        let v = g.symbol_node(sv);
        // d/dt (x^3) with ẋ = v  →  3 x^2 v
        let x3 = g.pow(x, 3);
        let d = g.time_derivative(x3, &[(sx, v)]);
        let got = g.eval(&[d], &[2.0, 0.0, 5.0]);
        assert_eq!(got[0], 3.0 * 4.0 * 5.0);
    }

    #[test]
    fn expand_and_truncate() {
        let (mut g, x, y, sx, _) = setup();
        // (1 + x + y)^2 with weight(x) = 1, weight(y) = 0, max degree 1
        let one = g.constant(1.0);
        let s = g.add([one, x, y]);
        let e = g.pow(s, 2);
        let full = g.expand(e, &Truncation::none()).unwrap();
        assert_eq!(full.terms.len(), 6);
        let mut w = vec![0; 2];
        w[sx as usize] = 1;
        let tr = Truncation {
            weight: w,
            max_degree: Some(1),
        };
        let p = g.expand(e, &tr).unwrap();
        // 1 + 2y + y^2 + 2x + 2xy  (x^2 dropped)
        assert_eq!(p.terms.len(), 5);
        assert!(!p.terms.contains_key(&vec![(sx, 2)]));
        assert_eq!(p.terms[&vec![(sx, 1)]], 2.0);
    }

    #[test]
    fn expand_rejects_non_polynomials() {
        let (mut g, x, _, _, _) = setup();
        let s = g.sin(x);
        assert!(g.expand(s, &Truncation::none()).is_err());
        let inv = g.pow(x, -1);
        assert!(g.expand(inv, &Truncation::none()).is_err());
    }

    #[test]
    fn poly_roundtrip_through_graph() {
        let (mut g, x, y, _, _) = setup();
        let a = g.add([x, y]);
        let c = g.constant(2.0);
        let b = g.add([x, c]);
        let e = g.mul([a, b]);
        let p = g.expand(e, &Truncation::none()).unwrap();
        let back = g.from_poly(&p);
        let vals = [0.3, 1.9];
        let (v1, v2) = (g.eval(&[e], &vals)[0], g.eval(&[back], &vals)[0]);
        assert!((v1 - v2).abs() < 1e-14);
        assert!((p.eval(&vals) - v1).abs() < 1e-14);
    }

    #[test]
    fn horner_form_evaluates_like_the_polynomial_and_saves_multiplications() {
        let (mut g, x, y, _, _) = setup();
        // (1 + x + y)^4 has 15 terms.
        let one = g.constant(1.0);
        let s = g.add([one, x, y]);
        let e = g.pow(s, 4);
        let p = g.expand(e, &Truncation::none()).unwrap();
        let flat = g.from_poly(&p);
        let horner = g.from_poly_horner(&p);
        let vals = [0.37, -1.21];
        let want = p.eval(&vals);
        let got = g.eval(&[flat, horner], &vals);
        assert!((got[0] - want).abs() < 1e-13);
        assert!((got[1] - want).abs() < 1e-13);
        let muls = |id| {
            crate::internal::optimize::Program::build(&g, &[id])
                .op_count()
                .muls
        };
        assert!(
            muls(horner) < muls(flat),
            "{} vs {}",
            muls(horner),
            muls(flat)
        );
    }

    #[test]
    fn poly_diff_matches_graph_diff() {
        let (mut g, x, y, sx, _) = setup();
        let x2 = g.pow(x, 2);
        let e = g.mul([x2, y]);
        let e = g.add([e, x]);
        let p = g.expand(e, &Truncation::none()).unwrap();
        let dp = p.diff(sx);
        let de = g.diff(e, sx);
        let vals = [1.5, -0.5];
        assert!((dp.eval(&vals) - g.eval(&[de], &vals)[0]).abs() < 1e-14);
    }
}
