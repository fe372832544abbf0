//! From graph nodes to a straight-line [`Program`]: pruning of zero outputs, common
//! subexpressions (every node used twice or more becomes one `let`), and operator
//! selection (negation and subtraction instead of multiplications by −1).

use super::expr::{Graph, Id, Node, Sym};

/// An expression of the straight-line program.
#[derive(Clone, Debug, PartialEq)]
pub enum PExpr {
    /// An input variable.
    Input(Sym),
    /// A literal.
    Const(f64),
    /// A previously computed temporary.
    Temp(usize),
    /// `-e`.
    Neg(Box<PExpr>),
    /// A sum; `true` marks a subtracted term.
    Add(Vec<(bool, PExpr)>),
    /// A product.
    Mul(Vec<PExpr>),
    /// `num / den`.
    Div(Box<PExpr>, Box<PExpr>),
    /// Integer power of an input or temporary.
    Pow(Box<PExpr>, i32),
    /// `sin`.
    Sin(Box<PExpr>),
    /// `cos`.
    Cos(Box<PExpr>),
}

/// Operation counts of a program.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OpCount {
    /// Additions and subtractions.
    pub adds: usize,
    /// Multiplications (an integer power p ≥ 2 counts p − 1).
    pub muls: usize,
    /// Divisions.
    pub divs: usize,
    /// Function calls (sin, cos, powi for |p| > 3).
    pub calls: usize,
    /// Negations.
    pub negs: usize,
}

impl OpCount {
    /// Total of all operations.
    pub fn total(&self) -> usize {
        self.adds + self.muls + self.divs + self.calls + self.negs
    }

    fn add(&mut self, o: OpCount) {
        self.adds += o.adds;
        self.muls += o.muls;
        self.divs += o.divs;
        self.calls += o.calls;
        self.negs += o.negs;
    }
}

/// A straight-line program: temporaries in order, then the nonzero outputs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Program {
    /// `let t<i> = temps[i];` in order (each refers only to earlier temporaries).
    pub temps: Vec<PExpr>,
    /// `(output slot, expression)` for every output that is not identically zero.
    pub outputs: Vec<(usize, PExpr)>,
    /// Number of output slots (zero slots included).
    pub slots: usize,
}

impl Program {
    /// Build the program computing `roots` (one per output slot).
    pub fn build(g: &Graph, roots: &[Id]) -> Program {
        Program::build_many(g, &[roots])[0].clone()
    }

    /// Build several programs at once; subexpressions are shared *within* each program.
    pub fn build_many(g: &Graph, groups: &[&[Id]]) -> Vec<Program> {
        groups.iter().map(|roots| build_one(g, roots)).collect()
    }

    /// The symbols the program reads, ascending.
    pub fn inputs(&self) -> Vec<Sym> {
        let mut out = Vec::new();
        for e in self.temps.iter().chain(self.outputs.iter().map(|(_, e)| e)) {
            collect_inputs(e, &mut out);
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    /// Operation counts of the whole program.
    pub fn op_count(&self) -> OpCount {
        let mut c = OpCount::default();
        for e in self.temps.iter().chain(self.outputs.iter().map(|(_, e)| e)) {
            c.add(count(e));
        }
        c
    }

    /// Evaluate the program (an interpreter of the straight-line form).
    pub fn eval(&self, values: &[f64], out: &mut [f64]) {
        let mut temps = Vec::with_capacity(self.temps.len());
        for e in &self.temps {
            let v = eval_expr(e, values, &temps);
            temps.push(v);
        }
        out.iter_mut().for_each(|o| *o = 0.0);
        for (slot, e) in &self.outputs {
            out[*slot] = eval_expr(e, values, &temps);
        }
    }
}

fn collect_inputs(e: &PExpr, out: &mut Vec<Sym>) {
    match e {
        PExpr::Input(s) => out.push(*s),
        PExpr::Const(_) | PExpr::Temp(_) => {}
        PExpr::Neg(x) | PExpr::Pow(x, _) | PExpr::Sin(x) | PExpr::Cos(x) => collect_inputs(x, out),
        PExpr::Add(ts) => ts.iter().for_each(|(_, t)| collect_inputs(t, out)),
        PExpr::Mul(fs) => fs.iter().for_each(|f| collect_inputs(f, out)),
        PExpr::Div(a, b) => {
            collect_inputs(a, out);
            collect_inputs(b, out);
        }
    }
}

fn count(e: &PExpr) -> OpCount {
    let mut c = OpCount::default();
    match e {
        PExpr::Input(_) | PExpr::Const(_) | PExpr::Temp(_) => {}
        PExpr::Neg(x) => {
            c.negs += 1;
            c.add(count(x));
        }
        PExpr::Add(ts) => {
            c.adds += ts.len().saturating_sub(1);
            // A leading subtracted term needs a negation.
            if ts.first().is_some_and(|(neg, _)| *neg) {
                c.negs += 1;
            }
            ts.iter().for_each(|(_, t)| c.add(count(t)));
        }
        PExpr::Mul(fs) => {
            c.muls += fs.len().saturating_sub(1);
            fs.iter().for_each(|f| c.add(count(f)));
        }
        PExpr::Div(a, b) => {
            c.divs += 1;
            c.add(count(a));
            c.add(count(b));
        }
        PExpr::Pow(x, p) => {
            if (2..=3).contains(p) {
                c.muls += (*p - 1) as usize;
            } else if *p == -1 {
                c.divs += 1;
            } else {
                c.calls += 1;
            }
            c.add(count(x));
        }
        PExpr::Sin(x) | PExpr::Cos(x) => {
            c.calls += 1;
            c.add(count(x));
        }
    }
    c
}

fn eval_expr(e: &PExpr, values: &[f64], temps: &[f64]) -> f64 {
    match e {
        PExpr::Input(s) => values[*s as usize],
        PExpr::Const(c) => *c,
        PExpr::Temp(i) => temps[*i],
        PExpr::Neg(x) => -eval_expr(x, values, temps),
        PExpr::Add(ts) => ts
            .iter()
            .map(|(neg, t)| {
                let v = eval_expr(t, values, temps);
                if *neg { -v } else { v }
            })
            .sum(),
        PExpr::Mul(fs) => fs.iter().map(|f| eval_expr(f, values, temps)).product(),
        PExpr::Div(a, b) => eval_expr(a, values, temps) / eval_expr(b, values, temps),
        PExpr::Pow(x, p) => eval_expr(x, values, temps).powi(*p),
        PExpr::Sin(x) => eval_expr(x, values, temps).sin(),
        PExpr::Cos(x) => eval_expr(x, values, temps).cos(),
    }
}

fn children(n: &Node) -> &[Id] {
    match n {
        Node::Add(ch) | Node::Mul(ch) => ch,
        Node::Pow(x, _) | Node::Sin(x) | Node::Cos(x) => std::slice::from_ref(x),
        _ => &[],
    }
}

fn build_one(g: &Graph, roots: &[Id]) -> Program {
    let Some(max) = roots.iter().max() else {
        return Program::default();
    };
    // Reachability and use counts (one use per parent edge and per output).
    let size = max.index() + 1;
    let mut uses = vec![0u32; size];
    let mut reach = vec![false; size];
    let mut stack: Vec<Id> = Vec::new();
    for &r in roots {
        if g.as_const(r) == Some(0.0) {
            continue;
        }
        uses[r.index()] += 1;
        stack.push(r);
    }
    while let Some(n) = stack.pop() {
        if reach[n.index()] {
            continue;
        }
        reach[n.index()] = true;
        for &c in children(g.node(n)) {
            uses[c.index()] += 1;
            stack.push(c);
        }
    }
    // Which nodes become temporaries: used twice or more, or the base of a power.
    let mut materialize = vec![false; size];
    for i in 0..size {
        if !reach[i] {
            continue;
        }
        let node = g.node(Id(i as u32));
        let leaf = matches!(node, Node::Const(_) | Node::Sym(_));
        if !leaf && uses[i] >= 2 {
            materialize[i] = true;
        }
        if let Node::Pow(x, _) = node
            && !matches!(g.node(*x), Node::Const(_) | Node::Sym(_))
        {
            materialize[x.index()] = true;
        }
    }
    let mut temp_of = vec![usize::MAX; size];
    let mut temps = Vec::new();
    for i in 0..size {
        if reach[i] && materialize[i] {
            let e = lower(g, Id(i as u32), &temp_of, true);
            temp_of[i] = temps.len();
            temps.push(e);
        }
    }
    let mut outputs = Vec::new();
    for (slot, &r) in roots.iter().enumerate() {
        if g.as_const(r) == Some(0.0) {
            continue;
        }
        outputs.push((slot, lower(g, r, &temp_of, false)));
    }
    Program {
        temps,
        outputs,
        slots: roots.len(),
    }
}

/// The expression of node `id`, referring to temporaries where they exist
/// (except for `id` itself when it is being defined: `defining`).
fn lower(g: &Graph, id: Id, temp_of: &[usize], defining: bool) -> PExpr {
    if !defining && temp_of.get(id.index()).is_some_and(|&t| t != usize::MAX) {
        return PExpr::Temp(temp_of[id.index()]);
    }
    let sub = |c: Id| lower(g, c, temp_of, false);
    match g.node(id) {
        Node::Const(b) => PExpr::Const(f64::from_bits(*b)),
        Node::Sym(s) => PExpr::Input(*s),
        Node::Add(ch) => {
            let mut terms: Vec<(bool, PExpr)> = ch
                .iter()
                .map(|&c| match sub(c) {
                    PExpr::Neg(x) => (true, *x),
                    PExpr::Const(v) if v < 0.0 => (true, PExpr::Const(-v)),
                    e => (false, e),
                })
                .collect();
            // Prefer a positive first term: a - b rather than -b + a.
            if let Some(pos) = terms.iter().position(|(neg, _)| !neg) {
                let t = terms.remove(pos);
                terms.insert(0, t);
            }
            PExpr::Add(terms)
        }
        Node::Mul(ch) => {
            let mut negate = false;
            let mut num = Vec::new();
            let mut den = Vec::new();
            for &c in ch.iter() {
                match g.node(c) {
                    Node::Const(b) => {
                        let v = f64::from_bits(*b);
                        if v < 0.0 {
                            negate = true;
                        }
                        if v.abs() != 1.0 {
                            num.push(PExpr::Const(v.abs()));
                        }
                    }
                    Node::Pow(x, -1) if temp_of[c.index()] == usize::MAX => den.push(sub(*x)),
                    _ => num.push(sub(c)),
                }
            }
            let numer = match num.len() {
                0 => PExpr::Const(1.0),
                1 => num.pop().unwrap_or(PExpr::Const(1.0)),
                _ => PExpr::Mul(num),
            };
            let e = match den.len() {
                0 => numer,
                1 => PExpr::Div(Box::new(numer), Box::new(den.remove(0))),
                _ => PExpr::Div(Box::new(numer), Box::new(PExpr::Mul(den))),
            };
            if negate { PExpr::Neg(Box::new(e)) } else { e }
        }
        Node::Pow(x, p) => {
            if *p == -1 {
                PExpr::Div(Box::new(PExpr::Const(1.0)), Box::new(sub(*x)))
            } else {
                PExpr::Pow(Box::new(sub(*x)), *p)
            }
        }
        Node::Sin(x) => PExpr::Sin(Box::new(sub(*x))),
        Node::Cos(x) => PExpr::Cos(Box::new(sub(*x))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_subexpression_becomes_one_temporary() {
        let mut g = Graph::new();
        let a = g.new_symbol("a");
        let b = g.new_symbol("b");
        let (an, bn) = (g.symbol_node(a), g.symbol_node(b));
        let ab = g.add([an, bn]);
        let o1 = g.mul([ab, an]);
        let o2 = g.mul([ab, bn]);
        let p = Program::build(&g, &[o1, o2]);
        assert_eq!(p.temps.len(), 1);
        let mut out = [0.0; 2];
        p.eval(&[2.0, 3.0], &mut out);
        assert_eq!(out, [10.0, 15.0]);
    }

    #[test]
    fn zero_outputs_are_pruned() {
        let mut g = Graph::new();
        let a = g.new_symbol("a");
        let an = g.symbol_node(a);
        let z = g.constant(0.0);
        let p = Program::build(&g, &[z, an, z]);
        assert_eq!(p.outputs.len(), 1);
        assert_eq!(p.outputs[0].0, 1);
        assert_eq!(p.slots, 3);
    }

    #[test]
    fn negation_and_subtraction_instead_of_minus_one() {
        let mut g = Graph::new();
        let a = g.new_symbol("a");
        let b = g.new_symbol("b");
        let (an, bn) = (g.symbol_node(a), g.symbol_node(b));
        let d = g.sub(an, bn);
        let p = Program::build(&g, &[d]);
        let c = p.op_count();
        assert_eq!(c.muls, 0);
        assert_eq!(c.adds, 1);
        assert_eq!(c.negs, 0);
        let mut out = [0.0];
        p.eval(&[5.0, 3.0], &mut out);
        assert_eq!(out[0], 2.0);
    }

    #[test]
    fn program_matches_graph_interpreter() {
        let mut g = Graph::new();
        let a = g.new_symbol("a");
        let b = g.new_symbol("b");
        let (an, bn) = (g.symbol_node(a), g.symbol_node(b));
        let s = g.add([an, bn]);
        let s3 = g.pow(s, 3);
        let q = g.div(s3, bn);
        let sn = g.sin(an);
        let e = g.sub(q, sn);
        let vals = [0.4, 1.7];
        let p = Program::build(&g, &[e]);
        let mut out = [0.0];
        p.eval(&vals, &mut out);
        let want = g.eval(&[e], &vals)[0];
        assert!((out[0] - want).abs() < 1e-14 * want.abs().max(1.0));
    }
}
