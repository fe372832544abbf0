//! [`Program`]s → Rust source: `quote!` tokens → `syn::File` → prettyplease text.
//!
//! Names go through [`ident`], the one identifier helper; literals through [`float`]
//! (shortest round-trip). No format string ever builds code.

use proc_macro2::TokenStream;
use quote::{format_ident, quote};

use super::expr::Sym;
use super::kane::{EquationsOfMotion, RuntimeInverseKind, SpinMatrices, SymbolKind};
use super::tokens::{float, ident, index, variant};

use super::optimize::{OpCount, PExpr, Program};
use crate::model::{ModelSpec, Motion, TorqueLaw};
use crate::plan::{self, Plan};

fn expr_tokens(e: &PExpr, names: &[TokenStream]) -> TokenStream {
    expr_generic(e, names, None)
}

/// [`expr_tokens`] in a program generic over `T: kanegen_runtime::Value` when `generic` is
/// `Some(constant)` (the symbols that are numbers): every number that meets a `T` becomes
/// one, `T::from(…)` of the largest constant subexpression, so that all arithmetic with a
/// state is between `T`s (the same IEEE operations in the same order as the `f64` text).
fn expr_generic(e: &PExpr, names: &[TokenStream], generic: Option<&[bool]>) -> TokenStream {
    if let Some(constant) = generic
        && is_constant(e, constant)
    {
        let plain = expr_generic(e, names, None);
        return quote!(T::from(#plain));
    }
    let atom = |x: &PExpr| atom_generic(x, names, generic);
    let term = |x: &PExpr| term_generic(x, names, generic);
    match e {
        PExpr::Input(s) => {
            let n = &names[*s as usize];
            quote!(#n)
        }
        PExpr::Const(c) => float(*c),
        PExpr::Temp(i) => {
            let n = format_ident!("e{}", *i);
            quote!(#n)
        }
        PExpr::Neg(x) => {
            let x = atom(x);
            quote!(-#x)
        }
        PExpr::Add(ts) => {
            let mut out = TokenStream::new();
            for (k, (neg, t)) in ts.iter().enumerate() {
                let tt = term(t);
                out.extend(match (k, neg) {
                    (0, false) => quote!(#tt),
                    (0, true) => quote!(-#tt),
                    (_, false) => quote!(+ #tt),
                    (_, true) => quote!(- #tt),
                });
            }
            out
        }
        PExpr::Mul(fs) => {
            let mut out = TokenStream::new();
            for (k, f) in fs.iter().enumerate() {
                let a = atom(f);
                out.extend(if k == 0 { quote!(#a) } else { quote!(* #a) });
            }
            out
        }
        PExpr::Div(a, b) => {
            let a = term(a);
            let b = atom(b);
            quote!(#a / #b)
        }
        PExpr::Pow(x, p) => {
            let x = atom(x);
            match p {
                2 => quote!(#x * #x),
                3 => quote!(#x * #x * #x),
                _ => {
                    let p = proc_macro2::Literal::i32_unsuffixed(*p);
                    quote!(#x.powi(#p))
                }
            }
        }
        PExpr::Sin(x) => {
            let x = atom(x);
            quote!(#x.sin())
        }
        PExpr::Cos(x) => {
            let x = atom(x);
            quote!(#x.cos())
        }
    }
}

/// True when [`expr_generic`] writes `e` as one `T::from(…)` call.
fn converted(e: &PExpr, generic: Option<&[bool]>) -> bool {
    generic.is_some_and(|c| is_constant(e, c))
}

/// Tokens safe as an operand of `*` and `/` (parenthesised sums).
fn atom_generic(e: &PExpr, names: &[TokenStream], generic: Option<&[bool]>) -> TokenStream {
    let t = expr_generic(e, names, generic);
    if converted(e, generic) {
        return t;
    }
    match e {
        PExpr::Add(ts) if ts.len() > 1 => quote!((#t)),
        PExpr::Add(ts) if ts.first().is_some_and(|(neg, _)| *neg) => quote!((#t)),
        PExpr::Div(..) | PExpr::Neg(_) | PExpr::Pow(..) => quote!((#t)),
        PExpr::Const(c) if *c < 0.0 => quote!((#t)),
        _ => t,
    }
}

/// Tokens safe as a term of a sum (products need no parentheses).
fn term_generic(e: &PExpr, names: &[TokenStream], generic: Option<&[bool]>) -> TokenStream {
    let t = expr_generic(e, names, generic);
    if converted(e, generic) {
        return t;
    }
    match e {
        PExpr::Add(ts) if ts.len() > 1 => quote!((#t)),
        PExpr::Neg(_) => quote!((#t)),
        PExpr::Const(c) if *c < 0.0 => quote!((#t)),
        _ => t,
    }
}

/// What an emitted method reads, so its prologue loads exactly that.
struct Prologue {
    /// The program reads ω or ω̇.
    uses_spin: bool,
    body: TokenStream,
}

/// Where a program's ω and ω̇ come from.
#[derive(Clone, Copy, PartialEq)]
enum Spin {
    /// The `hub: kanegen_runtime::HubState` argument of a `Model` method.
    Hub,
    /// The `spin: (Lanes, Lanes)` argument of a lane function.
    Tuple,
}

/// Load statements for the inputs a program reads.
fn prologue(eom: &EquationsOfMotion, used: &[Sym], names: &[TokenStream], from: Spin) -> Prologue {
    let mut body = TokenStream::new();
    let mut spin = false;
    for &s in used {
        let n = &names[s as usize];
        match &eom.symbols[s as usize] {
            SymbolKind::Coordinate(i) => {
                let i = index(*i);
                body.extend(quote!(let #n = q[#i];));
            }
            SymbolKind::Speed(i) => {
                let i = index(*i);
                body.extend(quote!(let #n = u[#i];));
            }
            SymbolKind::Direction(i) => {
                let i = index(*i);
                body.extend(quote!(let #n = v[#i];));
            }
            SymbolKind::HubRate | SymbolKind::HubAcceleration => spin = true,
            // Read where they are used (`K[j]`, `self.k[j]`, …: see `symbol_reads`).
            SymbolKind::Parameter(_) | SymbolKind::Compound(_) | SymbolKind::Gain(_) => {}
            SymbolKind::Acceleration(_) | SymbolKind::Spatial(_) => {
                unreachable!("generated methods never read accelerations or spatial symbols")
            }
        }
    }
    if spin {
        let w = &names[eom.omega as usize];
        let wd = &names[eom.omega_dot as usize];
        let uw = used.contains(&eom.omega);
        let uwd = used.contains(&eom.omega_dot);
        let load = match from {
            Spin::Tuple => {
                let pw = if uw { quote!(#w) } else { quote!(_) };
                let pwd = if uwd { quote!(#wd) } else { quote!(_) };
                quote!(let (#pw, #pwd) = spin;)
            }
            Spin::Hub => {
                let mut b = TokenStream::new();
                if uw {
                    b.extend(quote!(let #w = hub.omega;));
                }
                if uwd {
                    b.extend(quote!(let #wd = hub.omega_dot;));
                }
                b
            }
        };
        let mut b = load;
        b.extend(body);
        body = b;
    }
    Prologue {
        uses_spin: spin,
        body,
    }
}

/// `hub`, or `_hub` when the program reads neither ω nor ω̇.
fn hub_arg(pro: &Prologue) -> syn::Ident {
    if pro.uses_spin {
        ident("hub")
    } else {
        ident("_hub")
    }
}

/// How generated code reads each symbol of the graph: a state symbol by its name (a local
/// the prologue binds); a coefficient, compound or gain where it is used — `COEF[i]`,
/// `K[j]`, `G[j]` (the model file's values, consts), `self.coef[i]`, `self.k[j]`,
/// `self.g[j]` with run-time parameters (`instance`).
fn symbol_reads(eom: &EquationsOfMotion, instance: bool) -> Vec<TokenStream> {
    let table = |konst: &str, field: &str, i: usize| -> TokenStream {
        let i = index(i);
        if instance {
            let f = ident(field);
            quote!(self.#f[#i])
        } else {
            let c = format_ident!("{}", konst);
            quote!(#c[#i])
        }
    };
    (0..eom.graph.symbol_count())
        .map(|s| match &eom.symbols[s] {
            SymbolKind::Parameter(_) => table("COEF", "coef", coefficient_index(eom, s as Sym)),
            SymbolKind::Compound(j) => table("K", "k", *j),
            SymbolKind::Gain(j) => table("G", "g", *j),
            _ => {
                let n = ident(eom.graph.symbol_name(s as Sym));
                quote!(#n)
            }
        })
        .collect()
}

/// The name of the value table of panel `name` (`VALUES_<NAME>`).
fn panel_values_name(name: &str) -> String {
    format!("VALUES_{}", name.to_uppercase())
}

/// The position of a run-time coefficient's symbol in the model's `coef` array.
fn coefficient_index(eom: &EquationsOfMotion, s: Sym) -> usize {
    eom.coefficients
        .iter()
        .position(|&(_, cs)| cs == s)
        .unwrap_or_else(|| unreachable!("symbol {s} is not a run-time coefficient"))
}

fn program_body(p: &Program, names: &[TokenStream], out: &syn::Ident) -> TokenStream {
    program_body_split(p, names, &[(out.clone(), p.slots)])
}

/// The body of a program whose output slots are laid out over several arrays in order:
/// `segments[k] = (array, length)`.
fn program_body_split(
    p: &Program,
    names: &[TokenStream],
    segments: &[(syn::Ident, usize)],
) -> TokenStream {
    program_body_typed(p, names, segments, None)
}

/// True when `e` reads no state input and no temporary (a number, however written: the
/// inputs `constant[s]` are numbers too — coefficients, compounds, gains).
fn is_constant(e: &PExpr, constant: &[bool]) -> bool {
    let c = |x: &PExpr| is_constant(x, constant);
    match e {
        PExpr::Const(_) => true,
        PExpr::Input(s) => constant.get(*s as usize).copied().unwrap_or(false),
        PExpr::Temp(_) => false,
        PExpr::Neg(x) | PExpr::Pow(x, _) | PExpr::Sin(x) | PExpr::Cos(x) => c(x),
        PExpr::Add(ts) => ts.iter().all(|(_, t)| c(t)),
        PExpr::Mul(fs) => fs.iter().all(c),
        PExpr::Div(a, b) => c(a) && c(b),
    }
}

/// `p` with every integer power above 3 written as a product (what `const fn`s can
/// evaluate: `powi` is not one), x·x·…·x in order as `kanegen_core::coef::power` does.
fn const_program(mut p: Program) -> Program {
    fn rewrite(e: &mut PExpr) {
        match e {
            PExpr::Pow(x, n) if *n > 3 => {
                rewrite(x);
                *e = PExpr::Mul(vec![(**x).clone(); *n as usize]);
            }
            PExpr::Neg(x) | PExpr::Pow(x, _) | PExpr::Sin(x) | PExpr::Cos(x) => rewrite(x),
            PExpr::Add(ts) => ts.iter_mut().for_each(|(_, t)| rewrite(t)),
            PExpr::Mul(fs) => fs.iter_mut().for_each(rewrite),
            PExpr::Div(a, b) => {
                rewrite(a);
                rewrite(b);
            }
            PExpr::Input(_) | PExpr::Const(_) | PExpr::Temp(_) => {}
        }
    }
    p.temps.iter_mut().for_each(rewrite);
    p.outputs.iter_mut().for_each(|(_, e)| rewrite(e));
    p
}

/// The body of a program in a `const fn`: its temporaries, then `array[i] = …;` for the
/// slots it writes, over arrays declared zeroed by the caller (`segments[k] = (array,
/// length)`, slots laid out over them in order).
fn const_body(p: &Program, names: &[TokenStream], segments: &[(syn::Ident, usize)]) -> TokenStream {
    let mut body = TokenStream::new();
    for (i, e) in p.temps.iter().enumerate() {
        let n = format_ident!("e{}", i);
        let t = expr_tokens(e, names);
        body.extend(quote!(let #n = #t;));
    }
    let mut start = 0;
    for (arr, len) in segments {
        let end = start + len;
        for (slot, e) in p.outputs.iter().filter(|(s, _)| (start..end).contains(s)) {
            let t = expr_tokens(e, names);
            let i = index(slot - start);
            body.extend(quote!(#arr[#i] = #t;));
        }
        start = end;
    }
    body
}

/// [`program_body_split`] over `f64` (`generic` `None`) or a generic
/// `T: kanegen_runtime::Value` (`generic` the symbols that are numbers, [`is_constant`]):
/// the same text but for numbers standing alone, which become `T::from(…)` (an operation
/// with a number and a `T` is a `T`).
fn program_body_typed(
    p: &Program,
    names: &[TokenStream],
    segments: &[(syn::Ident, usize)],
    generic: Option<&[bool]>,
) -> TokenStream {
    let value = |e: &PExpr| -> TokenStream { expr_generic(e, names, generic) };
    let zero = if generic.is_some() {
        quote!(T::from(0.0))
    } else {
        quote!(0.0)
    };
    let mut body = TokenStream::new();
    for (i, e) in p.temps.iter().enumerate() {
        let n = format_ident!("e{}", i);
        let t = value(e);
        body.extend(quote!(let #n = #t;));
    }
    let mut start = 0;
    for (arr, len) in segments {
        let end = start + len;
        let written = p
            .outputs
            .iter()
            .filter(|(s, _)| (start..end).contains(s))
            .count();
        if written < *len {
            body.extend(quote!(#arr.fill(#zero);));
        }
        for (slot, e) in p.outputs.iter().filter(|(s, _)| (start..end).contains(s)) {
            let t = value(e);
            let i = index(slot - start);
            body.extend(quote!(#arr[#i] = #t;));
        }
        start = end;
    }
    body
}

/// `evaluate_all`: M, f, ∂f/∂q and ∂f/∂u in one program, so their common
/// subexpressions are computed once (what an implicit step needs at each iterate).
fn evaluate_all_method(eom: &EquationsOfMotion, names: &[TokenStream], p: &Program) -> TokenStream {
    let inputs = p.inputs();
    let pro = prologue(eom, &inputs, names, Spin::Hub);
    let n = eom.dof;
    let reads =
        |kind: fn(&SymbolKind) -> bool| inputs.iter().any(|&s| kind(&eom.symbols[s as usize]));
    let uses_q = reads(|k| matches!(k, SymbolKind::Coordinate(_)));
    let uses_u = reads(|k| matches!(k, SymbolKind::Speed(_)));
    let hub = hub_arg(&pro);
    let q = if uses_q { quote!(q) } else { quote!(_q) };
    let u = if uses_u { quote!(u) } else { quote!(_u) };
    let ni = index(n);
    let nn = index(n * n);
    let qcheck = if uses_q {
        quote!(let q = &q[..#ni];)
    } else {
        quote!()
    };
    let ucheck = if uses_u {
        quote!(let u = &u[..#ni];)
    } else {
        quote!()
    };
    let segs = [
        (ident("m"), n * n),
        (ident("f"), n),
        (ident("dq"), n * n),
        (ident("du"), n * n),
    ];
    let body = program_body_split(p, names, &segs);
    let pro_body = pro.body;
    quote! {
        fn evaluate_all(
            &self,
            #hub: kanegen_runtime::HubState,
            #q: &[f64],
            #u: &[f64],
            m: &mut [f64],
            f: &mut [f64],
            dq: &mut [f64],
            du: &mut [f64],
        ) {
            #qcheck
            #ucheck
            let m = &mut m[..#nn];
            let f = &mut f[..#ni];
            let dq = &mut dq[..#nn];
            let du = &mut du[..#nn];
            #pro_body
            #body
        }
    }
}

/// How generated lane code computes u̇ (see `ModelEmitter::lane_rows_kind`).
#[derive(Clone, Copy, Debug, PartialEq)]
enum LaneAcceleration {
    /// The model's `acceleration` program (constant M folded in).
    Program,
    /// M and f, then a Cholesky solve at run time.
    Cholesky,
}

/// The emitted methods' programs, for inspection and operation counts.
pub struct Programs {
    /// M.
    pub mass: Program,
    /// f.
    pub forcing: Program,
    /// ∂f/∂q.
    pub forcing_dq: Program,
    /// ∂f/∂u.
    pub forcing_du: Program,
    /// ∂(M v)/∂q.
    pub mass_v_dq: Program,
    /// tip, energy, momentum.
    pub outputs: Program,
    /// M, f, ∂f/∂q, ∂f/∂u together (CSE across all four).
    pub all: Program,
}

impl Programs {
    /// Build the programs of every emitted method.
    pub fn new(eom: &EquationsOfMotion) -> Programs {
        let g = &eom.graph;
        Programs {
            mass: Program::build(g, &eom.mass),
            forcing: Program::build(g, &eom.forcing),
            forcing_dq: Program::build(g, &eom.forcing_dq),
            forcing_du: Program::build(g, &eom.forcing_du),
            mass_v_dq: Program::build(g, &eom.mass_v_dq),
            outputs: Program::build(g, &[eom.tip, eom.energy, eom.momentum]),
            all: Program::build(
                g,
                &[
                    eom.mass.as_slice(),
                    &eom.forcing,
                    &eom.forcing_dq,
                    &eom.forcing_du,
                ]
                .concat(),
            ),
        }
    }

    /// Operation counts per method, in emission order.
    pub fn counts(&self) -> [(&'static str, OpCount); 7] {
        [
            ("mass", self.mass.op_count()),
            ("forcing", self.forcing.op_count()),
            ("forcing_dq", self.forcing_dq.op_count()),
            ("forcing_du", self.forcing_du.op_count()),
            ("mass_v_dq", self.mass_v_dq.op_count()),
            ("outputs", self.outputs.op_count()),
            ("all", self.all.op_count()),
        ]
    }
}

/// A method `fn name(&self, hub, q, [u | v], out)` computing `p` into `out`.
fn method(
    eom: &EquationsOfMotion,
    names: &[TokenStream],
    fn_name: &str,
    second: Option<&str>,
    p: &Program,
) -> TokenStream {
    let inputs = p.inputs();
    let pro = prologue(eom, &inputs, names, Spin::Hub);
    let reads =
        |kind: fn(&SymbolKind) -> bool| inputs.iter().any(|&s| kind(&eom.symbols[s as usize]));
    let uses_q = reads(|k| matches!(k, SymbolKind::Coordinate(_)));
    let fname = ident(fn_name);
    let hub = hub_arg(&pro);
    let q = if uses_q { quote!(q) } else { quote!(_q) };
    let out = ident("out");
    let n = index(eom.dof);
    let len = index(p.slots);
    let body = program_body(p, names, &out);
    let pro_body = pro.body;
    let qcheck = if uses_q {
        quote!(let q = &q[..#n];)
    } else {
        quote!()
    };
    let Some(second) = second else {
        return quote! {
            fn #fname(&self, #hub: kanegen_runtime::HubState, #q: &[f64], #out: &mut [f64]) {
                #qcheck
                let #out = &mut #out[..#len];
                #pro_body
                #body
            }
        };
    };
    let uses_second = if second == "v" {
        reads(|k| matches!(k, SymbolKind::Direction(_)))
    } else {
        reads(|k| matches!(k, SymbolKind::Speed(_)))
    };
    let sname = if uses_second {
        ident(second)
    } else {
        ident(&format!("_{second}"))
    };
    let scheck = if uses_second {
        quote!(let #sname = &#sname[..#n];)
    } else {
        quote!()
    };
    quote! {
        fn #fname(&self, #hub: kanegen_runtime::HubState, #q: &[f64], #sname: &[f64], #out: &mut [f64]) {
            #qcheck
            #scheck
            let #out = &mut #out[..#len];
            #pro_body
            #body
        }
    }
}

/// The inputs of `p` other than accelerations, the statements loading its accelerations
/// from `u_dot`, and whether it reads any (the required torque's programs).
fn acceleration_loads(
    eom: &EquationsOfMotion,
    names: &[TokenStream],
    p: &Program,
) -> (Vec<Sym>, TokenStream, bool) {
    let (acc, rest): (Vec<Sym>, Vec<Sym>) = p
        .inputs()
        .into_iter()
        .partition(|&s| matches!(eom.symbols[s as usize], SymbolKind::Acceleration(_)));
    let mut loads = TokenStream::new();
    for &s in &acc {
        if let SymbolKind::Acceleration(i) = eom.symbols[s as usize] {
            let (n, i) = (&names[s as usize], index(i));
            loads.extend(quote!(let #n = u_dot[#i];));
        }
    }
    (rest, loads, !acc.is_empty())
}

/// A module-level function evaluating `p` over any `T: kanegen_runtime::Value` — `f64` for
/// one state, `kanegen_runtime::Lanes` for [`LANES`](kanegen_runtime) states at once, bit for
/// bit the one-state result in every lane: `fn name(spin, q, u, u_dot, out)`, the hub
/// motion given (the arguments a program does not read are named `_…`). One text for both
/// (`#[inline(always)]`: each caller, in its own module and so its own codegen unit, gets
/// its own copy). Returns the function and whether the program reads ω or ω̇.
fn generic_function(
    eom: &EquationsOfMotion,
    names: &[TokenStream],
    name: &str,
    doc: &str,
    p: &Program,
) -> (TokenStream, bool) {
    let (rest, loads, reads_acc) = acceleration_loads(eom, names, p);
    let pro = prologue(eom, &rest, names, Spin::Tuple);
    let reads =
        |kind: fn(&SymbolKind) -> bool| rest.iter().any(|&s| kind(&eom.symbols[s as usize]));
    let n = index(eom.dof);
    let len = index(p.slots);
    let arg = |used: bool, name: &str| -> (syn::Ident, TokenStream) {
        if used {
            let id = ident(name);
            (id.clone(), quote!(let #id = &#id[..#n];))
        } else {
            (ident(&format!("_{name}")), TokenStream::new())
        }
    };
    let (qn, cq) = arg(reads(|k| matches!(k, SymbolKind::Coordinate(_))), "q");
    let (un, cu) = arg(reads(|k| matches!(k, SymbolKind::Speed(_))), "u");
    let (an, ca) = arg(reads_acc, "u_dot");
    let spin = if pro.uses_spin {
        quote!(spin)
    } else {
        quote!(_spin)
    };
    let constant: Vec<bool> = eom
        .symbols
        .iter()
        .map(|k| {
            matches!(
                k,
                SymbolKind::Parameter(_) | SymbolKind::Compound(_) | SymbolKind::Gain(_)
            )
        })
        .collect();
    let body = program_body_typed(p, names, &[(ident("out"), p.slots)], Some(&constant));
    let pro_body = pro.body;
    let fname = ident(name);
    let tokens = quote! {
        #[doc = #doc]
        #[inline(always)]
        fn #fname<T: kanegen_runtime::Value>(
            #spin: (T, T),
            #qn: &[T],
            #un: &[T],
            #an: &[T],
            out: &mut [T],
        ) {
            #cq
            #cu
            #ca
            let out = &mut out[..#len];
            #pro_body
            #loads
            #body
        }
    };
    (tokens, pro.uses_spin)
}

/// `(hub.omega, hub.omega_dot)` for a program that reads the hub motion, `(0.0, 0.0)`
/// otherwise, and the hub argument's name to go with it.
fn spin_of_hub(reads: bool) -> (syn::Ident, TokenStream) {
    if reads {
        (ident("hub"), quote!((hub.omega, hub.omega_dot)))
    } else {
        (ident("_hub"), quote!((0.0, 0.0)))
    }
}

/// `Model::outputs`: the outputs program (tip, energy, momentum), with ω read for the
/// `Outputs` value and θ from q\[0\] (free hub) or the hub state.
fn outputs_method(eom: &EquationsOfMotion, names: &[TokenStream], p: &Program) -> TokenStream {
    let mut all = p.inputs();
    all.push(eom.omega);
    all.sort_unstable();
    all.dedup();
    let pro = prologue(eom, &all, names, Spin::Hub);
    let n = index(eom.dof);
    let uses_u = all
        .iter()
        .any(|&s| matches!(eom.symbols[s as usize], SymbolKind::Speed(_)));
    let uname = if uses_u { quote!(u) } else { quote!(_u) };
    let ucheck = if uses_u {
        quote!(let u = &u[..#n];)
    } else {
        quote!()
    };
    let body = program_body(p, names, &ident("out"));
    let pro_body = pro.body;
    // The hub-rate symbol is named `omega` for both hub kinds (field shorthand below).
    debug_assert_eq!(names[eom.omega as usize].to_string(), "omega");
    let (hub, theta) = if eom.free_hub {
        (ident("_hub"), quote!(q[0]))
    } else {
        (ident("hub"), quote!(hub.theta))
    };
    quote! {
        fn outputs(&self, #hub: kanegen_runtime::HubState, q: &[f64], #uname: &[f64]) -> kanegen_runtime::Outputs {
            let q = &q[..#n];
            #ucheck
            let mut out = [0.0f64; 3];
            #pro_body
            #body
            kanegen_runtime::Outputs {
                omega,
                theta: #theta,
                tip: out[0],
                energy: out[1],
                momentum: out[2],
            }
        }
    }
}

/// Rust source of one model, formatted, starting with the `@generated` header.
pub fn emit_model(
    spec: &ModelSpec,
    eom: &EquationsOfMotion,
    spin: &SpinMatrices,
    source_path: &str,
    source_text: &str,
) -> String {
    ModelEmitter::new(spec, eom, spin, source_path, source_text).emit()
}

/// The emitter of one model file: one method per generated item, each returning its
/// tokens (or, for the header, its text), and [`ModelEmitter::emit`] putting them in
/// file order.
struct ModelEmitter<'a> {
    spec: &'a ModelSpec,
    eom: &'a EquationsOfMotion,
    spin: &'a SpinMatrices,
    source_path: &'a str,
    source_text: &'a str,
    /// How the code reads every symbol of the graph ([`symbol_reads`]).
    names: Vec<TokenStream>,
    progs: Programs,
    /// The strategy decisions ([`crate::plan`]), made once from the model's shape.
    plan: Plan,
    /// Forcing, acceleration and Jacobians are emitted as linear tables (the plan's
    /// [`plan::Equations::TableDriven`]).
    table_driven: bool,
}

/// The programs of a model with lanes as generic functions ([`ModelEmitter::generic_programs`]).
struct Generic {
    /// The generic functions and `mod lanes`.
    items: TokenStream,
    /// `Model::mass` and `Model::forcing` calling them (a state-dependent M).
    mass: Option<TokenStream>,
    forcing: Option<TokenStream>,
    /// `Model::outputs` calling them.
    outputs: TokenStream,
    /// `impl RequiredTorque` (and for a constant M `impl Acceleration`) calling them.
    impls: TokenStream,
    /// The capability fields they provide.
    caps: TokenStream,
}

/// The evaluation methods of `impl Model` and the static tables some of them read.
struct Methods {
    /// `mass`, `forcing`, `mass_v_dq`, `evaluate_all`, `outputs`, in the order of the
    /// impl block.
    methods: TokenStream,
    /// The capability impls (`Acceleration`, `RowLanes`, `StageLanes`) and inherent
    /// methods the trait methods call.
    impls: TokenStream,
    /// The fields of `Capabilities` these provide (`acceleration: Some(self),` …).
    caps: TokenStream,
    /// `OUTPUT_TABLES` items, when the outputs are table-driven.
    out_items: TokenStream,
    /// `FORCING_TABLE` / `ACCELERATION_TABLE`, when the equations are table-driven.
    table_items: TokenStream,
}

impl<'a> ModelEmitter<'a> {
    fn new(
        spec: &'a ModelSpec,
        eom: &'a EquationsOfMotion,
        spin: &'a SpinMatrices,
        source_path: &'a str,
        source_text: &'a str,
    ) -> Self {
        let names = symbol_reads(eom, !spec.parameters.is_empty());
        let plan = spec.plan();
        let table_driven = plan.equations == plan::Equations::TableDriven;
        // The plan is decided from the shape alone; the derivation must agree with it.
        assert!(
            !table_driven || (eom.linear && !eom.free_hub),
            "the plan's table-driven equations need a linear prescribed-hub derivation"
        );
        ModelEmitter {
            spec,
            eom,
            spin,
            source_path,
            source_text,
            names,
            progs: Programs::new(eom),
            plan,
            table_driven,
        }
    }

    /// The whole file: header comment, then the items in their fixed order, parsed as a
    /// `syn::File` (a malformed emission is a generator bug and panics with the tokens).
    fn emit(&self) -> String {
        let info = self.info_statics();
        // Named coefficients: the spin matrices are `const fn`s of them (`parameter_items`).
        let spin_statics = if self.eom.coefficients.is_empty() {
            self.spin_matrix_statics()
        } else {
            TokenStream::new()
        };
        let methods = self.methods();
        let (out_items, table_items) = (methods.out_items.clone(), methods.table_items.clone());
        let model_impl = self.model_impl(methods);
        let params = self.parameter_items();
        let tokens = quote! {
            #info
            #spin_statics
            #params
            #out_items
            #table_items
            #model_impl
        };
        let tokens_text = tokens.to_string();
        let file: syn::File = match syn::parse2(tokens) {
            Ok(f) => f,
            Err(e) => panic!(
                "emitter produced invalid Rust for model {}: {e}\n{tokens_text}",
                self.spec.name
            ),
        };
        let text = prettyplease::unparse(&file);
        self.header() + &self.annotate(text)
    }

    /// Comments for the lines of the tables a reviewer reads — the key and unit of each
    /// value of `VALUES`, where each compound coefficient is first used — appended to the
    /// formatted text (prettyplease keeps no comments; the tables' elements are one per
    /// line, see [`annotate_array`]).
    fn annotate(&self, text: String) -> String {
        if self.eom.coefficients.is_empty() {
            return text;
        }
        let spec = self.spec;
        let keys = |panel: Option<usize>| -> Vec<String> {
            kanegen_core::Parameter::ALL
                .iter()
                .map(|p| {
                    let key = match spec.key_owner(panel, *p) {
                        Some(i) => p.panel_path(&spec.panels[i].name),
                        None => p.as_str().to_owned(),
                    };
                    match p.unit() {
                        "" => key,
                        unit => format!("{key} ({unit})"),
                    }
                })
                .collect()
        };
        let mut text = text;
        if self.spec.panels.is_empty() {
            text = annotate_array(text, "pub const VALUES: [f64; 10] = [", false, &keys(None));
        } else {
            for (i, panel) in self.spec.panels.iter().enumerate() {
                let opener = format!("const {}: [f64; 10] = [", panel_values_name(&panel.name));
                text = annotate_array(text, &opener, false, &keys(Some(i)));
            }
        }
        annotate_array(text, "const fn compounds(", true, &self.eom.compound_uses)
    }

    /// The `@generated` comment: provenance, structure flags and operation counts, so a
    /// reviewer sees what changed in a regenerated file without reading the code.
    fn header(&self) -> String {
        let (spec, eom) = (self.spec, self.eom);
        let (mc, ms, lin) = (eom.mass_constant, eom.mass_symmetric, eom.linear);
        // Only non-default bases are named, so beam models' files are unchanged.
        let family = match spec.modes.transverse_family {
            kanegen_core::TransverseFamily::Beam => String::new(),
            f => format!("// transverse family: {f} (docs/physics.md §13)\n"),
        };
        let runtime = if spec.parameters.is_empty() {
            String::new()
        } else {
            let keys = spec.parameter_paths();
            let coefs: Vec<String> = eom.coefficients.iter().map(|(c, _)| c.name(spec)).collect();
            let inverse = match eom.runtime_inverse.as_ref().map(|r| r.kind) {
                Some(RuntimeInverseKind::Mass) => "; M inverted once per parameter set",
                Some(RuntimeInverseKind::DeformationBlock) => {
                    "; the deformation block of M inverted once per parameter set (bordered solve)"
                }
                None => "",
            };
            format!(
                "// run-time parameters (docs/physics.md §12): {}; coefficients {}{inverse}\n",
                keys.join(", "),
                coefs.join(", ")
            )
        };
        let values = match (eom.coefficients.is_empty(), spec.parameters.is_empty()) {
            (true, _) => String::new(),
            (false, true) => {
                let inverse = match eom.runtime_inverse.as_ref().map(|r| r.kind) {
                    Some(RuntimeInverseKind::Mass) => "; M inverted",
                    Some(RuntimeInverseKind::DeformationBlock) => {
                        "; the deformation block of M inverted (bordered solve)"
                    }
                    None => "",
                };
                format!(
                    "// values: VALUES; the programs read compounds K computed from them at compile \
                     time{inverse}\n"
                )
            }
            (false, false) => String::new(),
        };
        let bordered = if eom.bordered {
            "// acceleration: bordered solve, the constant deformation block of M inverted at \
             generation time\n"
        } else {
            ""
        };
        let lanes = match self.lane_rows_kind() {
            Some(LaneAcceleration::Program) => {
                "// CSV rows: acceleration, outputs and required torque also at 4 states at once\n"
            }
            Some(LaneAcceleration::Cholesky) => {
                "// mass, forcing, outputs and required torque also at 4 states at once (CSV \
                 rows; M and f: implicit stages)\n"
            }
            None => "",
        };
        let mut header = format!(
            "// @generated by kanegen-codegen from {} — do not edit\n\
             // model {}: order {}, hub {}, {} degrees of freedom\n\
             {family}{runtime}{values}// mass constant: {mc}, symmetric: {ms}; linear in the state: {lin}\n\
             {bordered}{lanes}\
             // operation counts after CSE (adds/muls/divs/calls/negs):\n",
            self.source_path,
            spec.name,
            spec.order.as_str(),
            spec.hub.motion.as_str(),
            eom.dof,
        );
        let symbolic = self.plan.outputs == plan::Outputs::Symbolic;
        let mut counts = self.progs.counts().to_vec();
        // Only bordered models list `acceleration`.
        let bordered_inverse = eom.runtime_inverse.as_ref().map(|r| r.kind)
            == Some(RuntimeInverseKind::DeformationBlock);
        if let (true, Some(ids)) = (eom.bordered || bordered_inverse, &eom.acceleration) {
            counts.push(("acceleration", Program::build(&eom.graph, ids).op_count()));
        }
        for (m, c) in counts {
            if m == "outputs" && !symbolic {
                header.push_str("//   outputs    table-driven quadrature (see OUTPUT_TABLES)\n");
                continue;
            }
            header.push_str(&format!(
                "//   {m:<10} {:>6} {:>6} {:>4} {:>4} {:>4}\n",
                c.adds, c.muls, c.divs, c.calls, c.negs
            ));
        }
        header.push('\n');
        header
    }

    /// `DOF`, `COORDINATES`, the initial state and `INFO`, the static description the
    /// runtime reads before evaluating anything.
    fn info_statics(&self) -> TokenStream {
        let (spec, eom) = (self.spec, self.eom);
        let n = index(eom.dof);
        let name = &spec.name;
        let coords = &eom.coordinates;
        let (q0, u0) = spec.initial_state();
        debug_assert_eq!(q0.len(), eom.dof);
        let q0: Vec<TokenStream> = q0.into_iter().map(float).collect();
        let u0: Vec<TokenStream> = u0.into_iter().map(float).collect();
        let order = variant(spec.order);
        let order = quote!(kanegen_runtime::Order::#order);
        let motion = self.motion_value();
        let sim = &spec.simulation;
        let (t_end, integ, step, rtol, atol) = (
            float(sim.t_end),
            variant(sim.integrator),
            float(sim.step),
            float(sim.rtol),
            float(sim.atol),
        );
        let j = float(spec.hub.inertia);
        let (mc, ms, lin) = (eom.mass_constant, eom.mass_symmetric, eom.linear);
        let (torque_static, torque_law) = self.torque_law_items();
        let (source_path, source_text) = (self.source_path, self.source_text);
        let panels = eom.panel_tips.iter().map(|(name, tip)| {
            let terms = tip.iter().map(|&(k, w)| {
                let (k, w) = (index(k), float(w));
                quote!((#k, #w))
            });
            quote!(kanegen_runtime::PanelInfo { name: #name, tip: &[#(#terms),*] })
        });
        // A model with run-time parameters copies INFO into each instance: a constant.
        let kw = if spec.parameters.is_empty() {
            quote!(static)
        } else {
            quote!(const)
        };
        quote! {
            /// The model file this code was generated from (`kanegen inspect` re-derives it).
            pub const SOURCE: (&str, &str) = (#source_path, #source_text);
            #torque_static

            /// Degrees of freedom (length of q and of u).
            pub const DOF: usize = #n;

            /// Names of the generalized coordinates.
            pub static COORDINATES: [&str; DOF] = [#(#coords),*];
            static INITIAL_Q: [f64; DOF] = [#(#q0),*];
            static INITIAL_U: [f64; DOF] = [#(#u0),*];

            /// Static description of the model.
            pub #kw INFO: kanegen_runtime::ModelInfo = kanegen_runtime::ModelInfo {
                name: #name,
                order: #order,
                motion: #motion,
                coordinates: &COORDINATES,
                hub_inertia: #j,
                mass_constant: #mc,
                mass_symmetric: #ms,
                linear: #lin,
                initial_q: &INITIAL_Q,
                initial_u: &INITIAL_U,
                simulation: kanegen_runtime::SimulationDefaults {
                    t_end: #t_end,
                    integrator: kanegen_runtime::Method::#integ,
                    step: #step,
                    rtol: #rtol,
                    atol: #atol,
                },
                torque_law: #torque_law,
                source: Some(SOURCE),
                panels: &[#(#panels),*],
            };
        }
    }

    /// The `kanegen_runtime::Motion` value of `INFO.motion`.
    fn motion_value(&self) -> TokenStream {
        match self.spec.hub.motion {
            Motion::SpinUp {
                steady_rate,
                ramp_time,
            } => {
                let (w, tt) = (float(steady_rate), float(ramp_time));
                quote!(kanegen_runtime::Motion::SpinUp { steady_rate: #w, ramp_time: #tt })
            }
            Motion::Free => quote!(kanegen_runtime::Motion::Free),
        }
    }

    /// `ND`, the five spin matrices and `SPIN_MATRICES`, the constant-spin
    /// linearisations the runtime's modal analysis reads without re-deriving.
    fn spin_matrix_statics(&self) -> TokenStream {
        let spin = self.spin;
        let value = spin_matrices_value();
        let nd = index(spin.nd);
        let (sm, sg, sk, s0, s1) = (
            matrix_literal(&spin.mass),
            matrix_literal(&spin.gyroscopic),
            matrix_literal(&spin.stiffness),
            matrix_literal(&spin.spin_zero),
            matrix_literal(&spin.spin_first),
        );
        quote! {
            /// Number of deformation coordinates.
            const ND: usize = #nd;
            static SPIN_MASS: [f64; ND * ND] = #sm;
            static SPIN_GYROSCOPIC: [f64; ND * ND] = #sg;
            static SPIN_STIFFNESS: [f64; ND * ND] = #sk;
            static SPIN_ZERO: [f64; ND * ND] = #s0;
            static SPIN_FIRST: [f64; ND * ND] = #s1;
            /// Zero- and first-order linearisations at constant spin.
            pub static SPIN_MATRICES: kanegen_runtime::SpinMatrices = #value;
        }
    }

    /// `TORQUE_LAW` and the value of `INFO.torque_law` (`None` without `[hub.torque]`): the
    /// law as data, applied at run time by `WithTorque`.
    fn torque_law_items(&self) -> (TokenStream, TokenStream) {
        let Some(law) = &self.spec.torque else {
            return (TokenStream::new(), quote!(None));
        };
        let value = match law {
            TorqueLaw::BangBang {
                magnitude,
                switch_time,
            } => {
                let (m, s) = (float(*magnitude), float(*switch_time));
                quote!(kanegen_runtime::TorqueLaw::BangBang { magnitude: #m, switch_time: #s })
            }
            TorqueLaw::Table { times, values } => {
                let ts: Vec<TokenStream> = times.iter().copied().map(float).collect();
                let vs: Vec<TokenStream> = values.iter().copied().map(float).collect();
                quote!(kanegen_runtime::TorqueLaw::Table {
                    times: std::borrow::Cow::Borrowed(&[#(#ts),*]),
                    values: std::borrow::Cow::Borrowed(&[#(#vs),*]),
                })
            }
            TorqueLaw::Pd {
                target_angle,
                stiffness,
                damping,
            } => {
                let (a, k, c) = (float(*target_angle), float(*stiffness), float(*damping));
                quote!(kanegen_runtime::TorqueLaw::Pd {
                    target_angle: #a,
                    stiffness: #k,
                    damping: #c,
                })
            }
        };
        (
            quote! {
                /// The `[hub.torque]` law of the model file (not in the equations above:
                /// `kanegen_runtime::torque::WithTorque` applies it).
                pub static TORQUE_LAW: kanegen_runtime::TorqueLaw = #value;
            },
            quote!(Some(&TORQUE_LAW)),
        )
    }

    /// `impl RequiredTorque` of a prescribed hub with symbolic outputs (nothing
    /// otherwise): τ_req = −F*_ω at (hub, q, u, u̇).
    fn required_torque_method(&self) -> TokenStream {
        let (eom, names) = (self.eom, &self.names);
        let Some(id) = eom.required_torque else {
            return TokenStream::new();
        };
        let p = Program::build(&eom.graph, &[id]);
        let (rest, loads, reads_acc) = acceleration_loads(eom, names, &p);
        let pro = prologue(eom, &rest, names, Spin::Hub);
        let reads =
            |kind: fn(&SymbolKind) -> bool| rest.iter().any(|&s| kind(&eom.symbols[s as usize]));
        let n = index(eom.dof);
        let arg = |used: bool, name: &str| {
            if used {
                ident(name)
            } else {
                ident(&format!("_{name}"))
            }
        };
        let uses_q = reads(|k| matches!(k, SymbolKind::Coordinate(_)));
        let uses_u = reads(|k| matches!(k, SymbolKind::Speed(_)));
        let (qn, un, an) = (arg(uses_q, "q"), arg(uses_u, "u"), arg(reads_acc, "u_dot"));
        let check = |used: bool, name: &syn::Ident| {
            if used {
                quote!(let #name = &#name[..#n];)
            } else {
                quote!()
            }
        };
        let (cq, cu, ca) = (
            check(uses_q, &qn),
            check(uses_u, &un),
            check(reads_acc, &an),
        );
        let body = program_body(&p, names, &ident("out"));
        let hub = hub_arg(&pro);
        let pro_body = pro.body;
        quote! {
            impl kanegen_runtime::RequiredTorque for Model {
                fn required_torque(&self, #hub: kanegen_runtime::HubState, #qn: &[f64], #un: &[f64], #an: &[f64]) -> f64 {
                    #cq
                    #cu
                    #ca
                    let mut out = [0.0f64; 1];
                    #pro_body
                    #loads
                    #body
                    out[0]
                }
            }
        }
    }

    /// The `Model` type (folded models; a model with run-time parameters has its struct in
    /// [`Self::parameter_items`]), its `impl kanegen_runtime::Model` with the evaluation
    /// methods spliced in, `capabilities`, and the capability impls.
    fn model_impl(&self, m: Methods) -> TokenStream {
        let Methods {
            methods,
            impls,
            caps,
            ..
        } = m;
        let required = if self.lane_rows_kind().is_some() {
            // With its lane twin in `generic_programs`.
            TokenStream::new()
        } else {
            self.required_torque_method()
        };
        let mut caps = caps;
        if !required.is_empty() {
            caps.extend(quote!(required_torque: Some(self),));
        }
        let params = !self.spec.parameters.is_empty();
        let (head, info, spin) = if params {
            (
                quote!(),
                quote!(
                    fn info(&self) -> &kanegen_runtime::ModelInfo {
                        &self.info
                    }
                ),
                quote!(&self.spin),
            )
        } else {
            (
                quote! {
                    /// The generated equations of motion.
                    pub struct Model;
                },
                quote!(
                    fn info(&self) -> &'static kanegen_runtime::ModelInfo {
                        &INFO
                    }
                ),
                quote!(&SPIN_MATRICES),
            )
        };
        let param_impl = if params {
            caps.extend(quote!(parameters: Some(self),));
            quote! {
                impl kanegen_runtime::Parameters for Model {
                    fn keys(&self) -> &'static [&'static str] {
                        &PARAMETERS
                    }
                    fn values(&self) -> &[f64] {
                        &self.values
                    }
                    fn with_values(
                        &self,
                        values: &[f64],
                    ) -> Result<Box<dyn kanegen_runtime::Model + Send>, kanegen_runtime::ParameterError> {
                        kanegen_runtime::check_parameters(&PARAMETERS, values).and_then(|()| {
                            let mut v = DEFAULTS;
                            v.copy_from_slice(values);
                            Model::with_parameters(v)
                                .map(|m| Box::new(m) as Box<dyn kanegen_runtime::Model + Send>)
                        })
                    }
                }
            }
        } else {
            TokenStream::new()
        };
        quote! {
            #head
            impl kanegen_runtime::Model for Model {
                #info
                #methods
                fn capabilities(&self) -> kanegen_runtime::Capabilities<'_> {
                    kanegen_runtime::Capabilities {
                        spin_matrices: Some(#spin),
                        #caps
                        ..kanegen_runtime::Capabilities::default()
                    }
                }
            }
            #param_impl
            #impls
            #required
        }
    }

    /// The evaluation methods in impl order, with the tables the table-driven ones read.
    fn methods(&self) -> Methods {
        let (eom, names, progs) = (self.eom, &self.names, &self.progs);
        let generic = self.generic_programs();
        let (m_forcing, jacobians, mut table_items) = self.forcing_methods();
        let (mut impls, mut caps) = if generic.is_some() {
            (TokenStream::new(), TokenStream::new())
        } else {
            self.acceleration_impl(&mut table_items)
        };
        let (m_mass, m_forcing, m_out, out_items) = match &generic {
            Some(g) => (
                g.mass
                    .clone()
                    .unwrap_or_else(|| method(eom, names, "mass", None, &progs.mass)),
                g.forcing.clone().unwrap_or(m_forcing),
                g.outputs.clone(),
                TokenStream::new(),
            ),
            None => {
                let (m_out, out_items) = self.outputs();
                (
                    method(eom, names, "mass", None, &progs.mass),
                    m_forcing,
                    m_out,
                    out_items,
                )
            }
        };
        let m_mvdq = method(eom, names, "mass_v_dq", Some("v"), &progs.mass_v_dq);
        // Sharing subexpressions across M, f and both Jacobians pays for small models; for
        // large ones the combined program only repeats the four methods' code (and doubles
        // the compile time), so `evaluate_all` calls the separate ones.
        let m_all = if self.plan.shared_evaluate_all {
            evaluate_all_method(eom, names, &progs.all)
        } else {
            let (dq, du, inherent) = jacobians;
            impls.extend(inherent);
            quote! {
                fn evaluate_all(
                    &self,
                    hub: kanegen_runtime::HubState,
                    q: &[f64],
                    u: &[f64],
                    m: &mut [f64],
                    f: &mut [f64],
                    dq: &mut [f64],
                    du: &mut [f64],
                ) {
                    kanegen_runtime::Model::mass(self, hub, q, m);
                    kanegen_runtime::Model::forcing(self, hub, q, u, f);
                    #dq
                    #du
                }
            }
        };
        let mut generic_items = TokenStream::new();
        if let Some(g) = generic {
            impls.extend(g.impls);
            caps.extend(g.caps);
            generic_items = g.items;
        }
        Methods {
            methods: quote! {
                #m_mass
                #m_forcing
                #m_mvdq
                #m_all
                #m_out
            },
            impls,
            caps,
            out_items: quote!(#out_items #generic_items),
            table_items,
        }
    }

    /// How a prescribed model computes u̇ for its CSV rows at several states at once
    /// (`None`: it does not; the runtime's provided method takes the states one by one):
    /// the unrolled programs of a model whose rows need u̇ for the required torque, with no
    /// run-time coefficients — its `acceleration` program when it has one (constant M),
    /// else M and f with a Cholesky solve (M symmetric, as `solve_acceleration` does).
    fn lane_rows_kind(&self) -> Option<LaneAcceleration> {
        let eom = self.eom;
        let kind = match self.plan.lanes? {
            plan::Lanes::Acceleration => LaneAcceleration::Program,
            plan::Lanes::Cholesky => LaneAcceleration::Cholesky,
        };
        // The plan is decided from the shape alone; the derivation must agree with it.
        assert!(
            eom.required_torque.is_some()
                && match kind {
                    LaneAcceleration::Program => eom.acceleration.is_some(),
                    LaneAcceleration::Cholesky => eom.mass_symmetric,
                },
            "the plan's lane programs need a required torque and {}",
            match kind {
                LaneAcceleration::Program => "an acceleration program (constant M)",
                LaneAcceleration::Cholesky => "a symmetric M",
            }
        );
        Some(kind)
    }

    /// The programs of a model with lanes ([`Self::lane_rows_kind`]) as one generic text each
    /// ([`generic_function`]): the outputs, the required torque and u̇ — its acceleration
    /// program (constant M), or M and f (a Cholesky solve). The scalar methods call them at
    /// `f64`; `mod lanes` holds `impl RowLanes` (and for M and f `impl StageLanes`), which
    /// call them at `Lanes`, in a codegen unit of its own (on two cores a rebuild takes the
    /// longer of the two, not their sum).
    fn generic_programs(&self) -> Option<Generic> {
        let kind = self.lane_rows_kind()?;
        let (eom, names, progs) = (self.eom, &self.names, &self.progs);
        let torque = Program::build(&eom.graph, &[eom.required_torque?]);
        let n = index(eom.dof);
        let mut items = TokenStream::new();
        let (f, _) = generic_function(
            eom,
            names,
            "outputs_program",
            " Tip, energy and momentum (`Model::outputs`, and `RowLanes::rows` at four states).",
            &progs.outputs,
        );
        items.extend(f);
        let (f, torque_spin) = generic_function(
            eom,
            names,
            "required_torque_program",
            " The required torque τ_req = −F*_ω at (q, u, u̇) (`RequiredTorque`, and the CSV rows).",
            &torque,
        );
        items.extend(f);
        let outputs = quote! {
            fn outputs(&self, hub: kanegen_runtime::HubState, q: &[f64], u: &[f64]) -> kanegen_runtime::Outputs {
                let mut out = [0.0f64; 3];
                outputs_program((hub.omega, hub.omega_dot), q, u, &[], &mut out);
                kanegen_runtime::Outputs {
                    omega: hub.omega,
                    theta: hub.theta,
                    tip: out[0],
                    energy: out[1],
                    momentum: out[2],
                }
            }
        };
        let (th, ts) = spin_of_hub(torque_spin);
        let mut impls = quote! {
            impl kanegen_runtime::RequiredTorque for Model {
                fn required_torque(&self, #th: kanegen_runtime::HubState, q: &[f64], u: &[f64], u_dot: &[f64]) -> f64 {
                    let mut out = [0.0f64; 1];
                    required_torque_program(#ts, q, u, u_dot, &mut out);
                    out[0]
                }
            }
        };
        let mut caps = quote!(required_torque: Some(self), row_lanes: Some(self),);
        let mut lane_programs = vec!["outputs", "required_torque"];
        let (mut mass, mut forcing) = (None, None);
        let mut stage_impl = TokenStream::new();
        let acceleration = match kind {
            LaneAcceleration::Program => {
                let ids = eom.acceleration.as_ref()?;
                let (f, spin) = generic_function(
                    eom,
                    names,
                    "acceleration_program",
                    " u̇ = M⁻¹ f, M⁻¹ read from the gains (`Acceleration`, and the CSV rows).",
                    &Program::build(&eom.graph, ids),
                );
                items.extend(f);
                let (h, sp) = spin_of_hub(spin);
                impls.extend(quote! {
                    impl kanegen_runtime::Acceleration for Model {
                        fn acceleration(&self, #h: kanegen_runtime::HubState, q: &[f64], u: &[f64], out: &mut [f64]) {
                            acceleration_program(#sp, q, u, &[], out);
                        }
                    }
                });
                caps.extend(quote!(acceleration: Some(self),));
                lane_programs.push("acceleration");
                quote! {
                    |spin, q, u, u_dot: &mut [kanegen_runtime::Lanes; #n]| {
                        acceleration_lanes(spin, q, u, &[], u_dot);
                        [true; kanegen_runtime::LANES]
                    }
                }
            }
            LaneAcceleration::Cholesky => {
                let nn = index(eom.dof * eom.dof);
                let (f, mass_spin) = generic_function(
                    eom,
                    names,
                    "mass_program",
                    " M (`Model::mass`, and at four states).",
                    &progs.mass,
                );
                items.extend(f);
                let (f, forcing_spin) = generic_function(
                    eom,
                    names,
                    "forcing_program",
                    " f (`Model::forcing`, and at four states).",
                    &progs.forcing,
                );
                items.extend(f);
                let (mh, ms) = spin_of_hub(mass_spin);
                let (fh, fs) = spin_of_hub(forcing_spin);
                mass = Some(quote! {
                    fn mass(&self, #mh: kanegen_runtime::HubState, q: &[f64], out: &mut [f64]) {
                        mass_program(#ms, q, &[], &[], out);
                    }
                });
                forcing = Some(quote! {
                    fn forcing(&self, #fh: kanegen_runtime::HubState, q: &[f64], u: &[f64], out: &mut [f64]) {
                        forcing_program(#fs, q, u, &[], out);
                    }
                });
                // The integrators' stages: the same programs at states of several times.
                caps.extend(quote!(stage_lanes: Some(self),));
                lane_programs.extend(["mass", "forcing"]);
                stage_impl = quote! {
                    impl kanegen_runtime::StageLanes for super::Model {
                        fn mass(
                            &self,
                            hub: &[kanegen_runtime::HubState; kanegen_runtime::LANES],
                            q: &[kanegen_runtime::Lanes],
                            out: &mut [kanegen_runtime::Lanes],
                        ) {
                            mass_lanes(kanegen_runtime::rows::spin(hub), q, &[], &[], out);
                        }
                        fn forcing(
                            &self,
                            hub: &[kanegen_runtime::HubState; kanegen_runtime::LANES],
                            q: &[kanegen_runtime::Lanes],
                            u: &[kanegen_runtime::Lanes],
                            out: &mut [kanegen_runtime::Lanes],
                        ) {
                            forcing_lanes(kanegen_runtime::rows::spin(hub), q, u, &[], out);
                        }
                    }
                };
                quote! {
                    |spin, q, u, u_dot: &mut [kanegen_runtime::Lanes; #n]| {
                        forcing_lanes(spin, q, u, &[], u_dot);
                        let mut m = [kanegen_runtime::Lanes::ZERO; #nn];
                        mass_lanes(spin, q, u, &[], &mut m);
                        kanegen_runtime::lanes::cholesky_solve::<#n>(&mut m, u_dot)
                    }
                }
            }
        };
        // One `Lanes` instance of each program, in this module's codegen unit: the rows
        // and the stages call the same one.
        let mut wrappers = TokenStream::new();
        for name in lane_programs {
            let (w, g) = (
                format_ident!("{}_lanes", name),
                format_ident!("{}_program", name),
            );
            wrappers.extend(quote! {
                #[inline(never)]
                fn #w(
                    spin: (kanegen_runtime::Lanes, kanegen_runtime::Lanes),
                    q: &[kanegen_runtime::Lanes],
                    u: &[kanegen_runtime::Lanes],
                    u_dot: &[kanegen_runtime::Lanes],
                    out: &mut [kanegen_runtime::Lanes],
                ) {
                    super::#g(spin, q, u, u_dot, out);
                }
            });
        }
        items.extend(quote! {
            /// The programs above at `LANES` states at once (`kanegen_runtime::lanes`): bit for
            /// bit the one-state results in every lane. For the CSV rows, and where M and f
            /// are here, for the stages of the implicit integrators.
            mod lanes {
                #wrappers
                impl kanegen_runtime::RowLanes for super::Model {
                    fn rows(
                        &self,
                        hub: &[kanegen_runtime::HubState; kanegen_runtime::LANES],
                        q: &[kanegen_runtime::Lanes],
                        u: &[kanegen_runtime::Lanes],
                        out: &mut [(kanegen_runtime::Outputs, f64); kanegen_runtime::LANES],
                    ) {
                        kanegen_runtime::rows::prescribed(
                            self,
                            hub,
                            q,
                            u,
                            out,
                            #acceleration,
                            |spin, q, u| {
                                let mut o = [kanegen_runtime::Lanes::ZERO; 3];
                                outputs_lanes(spin, q, u, &[], &mut o);
                                o
                            },
                            |spin, q, u, u_dot| {
                                let mut o = [kanegen_runtime::Lanes::ZERO; 1];
                                required_torque_lanes(spin, q, u, u_dot, &mut o);
                                o[0]
                            },
                        );
                    }
                }
                #stage_impl
            }
        });
        Some(Generic {
            items,
            mass,
            forcing,
            outputs,
            impls,
            caps,
        })
    }

    /// `forcing` (a trait method); the code of `evaluate_all` that computes ∂f/∂q and
    /// ∂f/∂u when it does not share one program (large models), with the inherent methods
    /// it calls; and for large linear models `FORCING_TABLE`, which all of them read.
    fn forcing_methods(
        &self,
    ) -> (
        TokenStream,
        (TokenStream, TokenStream, TokenStream),
        TokenStream,
    ) {
        let (eom, names, progs) = (self.eom, &self.names, &self.progs);
        if !self.table_driven {
            let f = method(eom, names, "forcing", Some("u"), &progs.forcing);
            let fdq = method(eom, names, "forcing_dq", Some("u"), &progs.forcing_dq);
            let fdu = method(eom, names, "forcing_du", Some("u"), &progs.forcing_du);
            let inherent = quote! {
                impl Model {
                    #fdq
                    #fdu
                }
            };
            return (
                f,
                (
                    quote!(self.forcing_dq(hub, q, u, dq);),
                    quote!(self.forcing_du(hub, q, u, du);),
                    inherent,
                ),
                TokenStream::new(),
            );
        }
        let items = linear_table(eom, &eom.forcing_polys, "FORCING_TABLE");
        let method = quote! {
            fn forcing(&self, hub: kanegen_runtime::HubState, q: &[f64], u: &[f64], out: &mut [f64]) {
                kanegen_runtime::linear_tables::eval(&FORCING_TABLE, (hub.omega, hub.omega_dot), q, u, out);
            }
        };
        let jac = |du: bool| {
            let out = if du { ident("du") } else { ident("dq") };
            quote!(kanegen_runtime::linear_tables::jacobian(&FORCING_TABLE, (hub.omega, hub.omega_dot), #du, #out);)
        };
        (method, (jac(false), jac(true), TokenStream::new()), items)
    }

    /// `impl Acceleration` when M is constant (u̇ = M⁻¹ f folded at generation time) or a
    /// free hub's deformation block is (the bordered solve, `EquationsOfMotion::bordered`):
    /// an unrolled program, or a call into `ACCELERATION_TABLE`, appended to `table_items`;
    /// and the capability field it provides.
    fn acceleration_impl(&self, table_items: &mut TokenStream) -> (TokenStream, TokenStream) {
        let eom = self.eom;
        let body = match &eom.acceleration {
            Some(_) if self.table_driven => {
                // M⁻¹ times the forcing's table, built on first use (a constant M).
                table_items.extend(quote! {
                    /// The acceleration's table: `FORCING_TABLE` with M⁻¹ (M constant) multiplied
                    /// in, built once, on first use.
                    static ACCELERATION_TABLE: std::sync::LazyLock<kanegen_runtime::linear_tables::LinearTable> =
                        std::sync::LazyLock::new(|| {
                            let mut m = vec![0.0f64; DOF * DOF];
                            kanegen_runtime::Model::mass(&Model, kanegen_runtime::HubState::default(), &[0.0f64; DOF], &mut m);
                            kanegen_runtime::linear_tables::premultiplied(&FORCING_TABLE, &m)
                                .expect("the generator found the mass matrix regular")
                        });
                });
                quote! {
                    fn acceleration(&self, hub: kanegen_runtime::HubState, q: &[f64], u: &[f64], out: &mut [f64]) {
                        kanegen_runtime::linear_tables::eval(&ACCELERATION_TABLE, (hub.omega, hub.omega_dot), q, u, out);
                    }
                }
            }
            Some(ids) => {
                let p = Program::build(&eom.graph, ids);
                method(eom, &self.names, "acceleration", Some("u"), &p)
            }
            None => return (TokenStream::new(), TokenStream::new()),
        };
        (
            quote! {
                impl kanegen_runtime::Acceleration for Model {
                    #body
                }
            },
            quote!(acceleration: Some(self),),
        )
    }

    /// The items of a model whose programs read named coefficients (nothing for a model
    /// whose values are folded into its numbers): the table of the model file's values
    /// (`VALUES`), the coefficients and compound coefficients as `const fn`s of them, the
    /// gains of a constant matrix's inverse, the spin matrices, and their values at the
    /// file's values (`COEF`, `K`, `G`, `SPIN`), which rustc computes at compile time and
    /// folds into the programs. With run-time parameters also `NP`, `PARAMETERS`,
    /// `DEFAULTS`, the `Model` struct, `MODEL` (the file's values) and
    /// `Model::with_parameters`, which evaluates the same functions per parameter set.
    fn parameter_items(&self) -> TokenStream {
        let (spec, eom) = (self.spec, self.eom);
        if eom.coefficients.is_empty() {
            return TokenStream::new();
        }
        let params = !spec.parameters.is_empty();
        let panels = !spec.panels.is_empty();
        let floats = |v: &super::params::Values| -> Vec<TokenStream> {
            v.iter().map(|&x| float(x)).collect()
        };
        // The values: one table of the ten keys (`[plate]`), or one per panel, each the
        // ten as that panel sees them (its plate and r0, the hub's J and the damping).
        let blocks = super::params::value_blocks(spec);
        let (values_ty, values_items) = if panels {
            let n = index(blocks.len());
            let names: Vec<syn::Ident> = spec
                .panels
                .iter()
                .map(|p| format_ident!("{}", panel_values_name(&p.name)))
                .collect();
            let items = spec
                .panels
                .iter()
                .zip(&names)
                .zip(&blocks)
                .map(|((p, n), b)| {
                    let doc = format!(
                        " The values panel `{}` reads, in the order of \
                     `kanegen_runtime::Parameter::ALL` (its plate's keys, its radius and its \
                     damping; the hub's as every panel reads it).",
                        p.name
                    );
                    let vals = floats(b);
                    quote! {
                        #[doc = #doc]
                        const #n: [f64; 10] = [#(#vals),*];
                    }
                });
            (
                quote!([[f64; 10]; #n]),
                quote! {
                    /// The model file's values that enter the equations, one table per panel
                    /// (docs/physics.md §10b, §12): a change of one of them changes a table,
                    /// not a program.
                    pub const VALUES: [[f64; 10]; #n] = [#(#names),*];
                    #(#items)*
                },
            )
        } else {
            let vals = floats(&blocks[0]);
            (
                quote!([f64; 10]),
                quote! {
                    /// The model file's values that enter the equations, in the order of
                    /// `kanegen_runtime::Parameter::ALL` (docs/physics.md §12): a change of one of them
                    /// changes this table, not a program.
                    pub const VALUES: [f64; 10] = [#(#vals),*];
                },
            )
        };
        let nc = index(eom.coefficients.len());
        let nk = index(eom.compounds.len());
        let coef_exprs = eom.coefficients.iter().map(|(c, _)| {
            let v = variant(c.coef);
            if panels {
                let p = index(super::params::value_block(spec, *c));
                quote!(kanegen_runtime::coef::Coef::#v.value(&v[#p]))
            } else {
                quote!(kanegen_runtime::coef::Coef::#v.value(v))
            }
        });
        let coef_doc = format!(
            " The coefficients the compounds and the spin matrices read ({}), from the values.",
            eom.coefficients
                .iter()
                .map(|(c, _)| format!("{} = {}", c.name(spec), c.symbol(spec)))
                .collect::<Vec<_>>()
                .join(", ")
        );
        let coef_names: Vec<syn::Ident> = eom
            .coefficients
            .iter()
            .map(|(c, _)| ident(&c.name(spec)))
            .collect();
        // compounds(c): number × product of coefficients, in the arithmetic of
        // `kanegen_core::coef::compound` (each power a product of its own).
        let mut used = vec![false; coef_names.len()];
        let compound_exprs: Vec<TokenStream> = eom
            .compounds
            .iter()
            .map(|terms| {
                let mut sum = TokenStream::new();
                for (k, (number, m)) in terms.iter().enumerate() {
                    let mut t = float(*number);
                    for &(s, e) in m {
                        let i = coefficient_index(eom, s);
                        used[i] = true;
                        let name = &coef_names[i];
                        let factor = if e == 1 {
                            quote!(#name)
                        } else {
                            let mut p = quote!(#name);
                            for _ in 1..e {
                                p = quote!(#p * #name);
                            }
                            quote!((#p))
                        };
                        t = quote!(#t * #factor);
                    }
                    sum = if k == 0 { t } else { quote!(#sum + #t) };
                }
                sum
            })
            .collect();
        let pattern: Vec<TokenStream> = coef_names
            .iter()
            .zip(&used)
            .map(|(n, &u)| if u { quote!(#n) } else { quote!(_) })
            .collect();
        let c_arg = if used.iter().any(|&u| u) {
            quote!(c)
        } else {
            quote!(_c)
        };
        let destructure = if used.iter().any(|&u| u) {
            quote!(let [#(#pattern),*] = *c;)
        } else {
            quote!()
        };
        let (gain_items, has_gains) = self.gain_items();
        let spin_fn = self.spin_matrices_fn();
        let g_value = if has_gains {
            quote! {
                match gains(&K) {
                    Some(g) => g,
                    None => panic!("the matrix inverted for the gains is singular at the model file's values"),
                }
            }
        } else {
            quote!([])
        };
        let spin_borrowed = quote! {
            kanegen_runtime::SpinMatrices {
                nd: ND,
                mass: std::borrow::Cow::Borrowed(&SPIN[0]),
                gyroscopic: std::borrow::Cow::Borrowed(&SPIN[1]),
                stiffness: std::borrow::Cow::Borrowed(&SPIN[2]),
                spin_zero: std::borrow::Cow::Borrowed(&SPIN[3]),
                spin_first: std::borrow::Cow::Borrowed(&SPIN[4]),
            }
        };
        let shared = quote! {
            #values_items
            /// Number of coefficients.
            const NC: usize = #nc;
            #[doc = #coef_doc]
            const fn coefficients(v: &#values_ty) -> [f64; NC] {
                [#(#coef_exprs),*]
            }
            /// Number of compound coefficients.
            const NK: usize = #nk;
            /// The compound coefficients the programs read, one per distinct term: a number of the
            /// mode set (its modal integrals, which no value of the model file changes) times a
            /// product of coefficients.
            const fn compounds(#c_arg: &[f64; NC]) -> [f64; NK] {
                #destructure
                [#(#compound_exprs),*]
            }
            #gain_items
            #spin_fn
            /// The coefficients at the model file's values.
            const COEF: [f64; NC] = coefficients(&VALUES);
            /// The compound coefficients at the model file's values (computed at compile time).
            const K: [f64; NK] = compounds(&COEF);
            /// The gains at the model file's values (computed at compile time).
            const G: [f64; NG] = #g_value;
            /// The spin matrices at the model file's values (computed at compile time).
            static SPIN: [[f64; ND * ND]; 5] = spin_matrices(&COEF);
        };
        if !params {
            return quote! {
                #shared
                /// Zero- and first-order linearisations at constant spin.
                pub static SPIN_MATRICES: kanegen_runtime::SpinMatrices = #spin_borrowed;
            };
        }
        let np = index(spec.parameters.len());
        let keys = spec.parameter_paths();
        let defaults: Vec<TokenStream> = spec
            .parameters
            .iter()
            .map(|&k| float(spec.key_value(k)))
            .collect();
        // Where each run-time value goes in the values: `POSITIONS` into the one table of
        // the `[plate]` form; of panels one assignment per table it enters (a panel's key
        // its panel's, the hub's and the damping's every panel's).
        let (positions_item, place_values) = if panels {
            let mut sets = TokenStream::new();
            for (j, k) in spec.parameters.iter().enumerate() {
                let (j, i) = (index(j), index(k.parameter as usize));
                let blocks: Vec<usize> = match k.panel {
                    Some(p) => vec![p],
                    None => (0..spec.panels.len())
                        .filter(|&b| spec.key_owner(Some(b), k.parameter).is_none())
                        .collect(),
                };
                for b in blocks.into_iter().map(index) {
                    sets.extend(quote!(v[#b][#i] = values[#j];));
                }
            }
            (TokenStream::new(), sets)
        } else {
            let positions: Vec<proc_macro2::Literal> = spec
                .parameters
                .iter()
                .map(|k| index(k.parameter as usize))
                .collect();
            (
                quote! {
                    /// Where each run-time parameter is in `VALUES`.
                    const POSITIONS: [usize; NP] = [#(#positions),*];
                },
                quote! {
                    for (&i, &x) in POSITIONS.iter().zip(&values) {
                        v[i] = x;
                    }
                },
            )
        };
        let set_j = if spec.is_runtime(kanegen_core::Parameter::HubInertia) {
            let k = index(kanegen_core::Parameter::HubInertia as usize);
            let at = if panels {
                quote!(v[0][#k])
            } else {
                quote!(v[#k])
            };
            quote!(let mut info = INFO; info.hub_inertia = #at;)
        } else {
            quote!(let info = INFO;)
        };
        let g_compute = if has_gains {
            quote! {
                gains(&k).ok_or_else(|| kanegen_runtime::ParameterError {
                    key: PARAMETERS.join(", "),
                    message: format!("the mass matrix is singular at {:?}", values),
                })?
            }
        } else {
            quote!([])
        };
        quote! {
            #shared
            /// Number of run-time parameters.
            pub const NP: usize = #np;
            /// The run-time parameters (`[parameters] runtime`), in the order of `Model::with_parameters`.
            pub static PARAMETERS: [&str; NP] = [#(#keys),*];
            /// Their values in the model file: the defaults, what `MODEL` evaluates with.
            pub static DEFAULTS: [f64; NP] = [#(#defaults),*];
            #positions_item
            /// The generated equations of motion with run-time parameters (docs/physics.md §12).
            pub struct Model {
                values: [f64; NP],
                coef: [f64; NC],
                k: [f64; NK],
                g: [f64; NG],
                info: kanegen_runtime::ModelInfo,
                spin: kanegen_runtime::SpinMatrices,
            }
            /// The model at the file's values.
            pub static MODEL: Model = Model {
                values: [#(#defaults),*],
                coef: COEF,
                k: K,
                g: G,
                info: INFO,
                spin: #spin_borrowed,
            };
            impl Model {
                /// The equations with these run-time parameter values (in the order of `PARAMETERS`).
                ///
                /// # Errors
                /// A value out of its key's range (the model file's rule, naming the key), or
                /// values for which the constant part of the mass matrix is singular.
                pub fn with_parameters(values: [f64; NP]) -> Result<Model, kanegen_runtime::ParameterError> {
                    kanegen_runtime::check_parameters(&PARAMETERS, &values)?;
                    let mut v = VALUES;
                    #place_values
                    #set_j
                    let coef = coefficients(&v);
                    let k = compounds(&coef);
                    let g = #g_compute;
                    let [mass, gyroscopic, stiffness, spin_zero, spin_first] = spin_matrices(&coef);
                    Ok(Model {
                        values,
                        coef,
                        k,
                        g,
                        info,
                        spin: kanegen_runtime::SpinMatrices {
                            nd: ND,
                            mass: std::borrow::Cow::Owned(mass.to_vec()),
                            gyroscopic: std::borrow::Cow::Owned(gyroscopic.to_vec()),
                            stiffness: std::borrow::Cow::Owned(stiffness.to_vec()),
                            spin_zero: std::borrow::Cow::Owned(spin_zero.to_vec()),
                            spin_first: std::borrow::Cow::Owned(spin_first.to_vec()),
                        },
                    })
                }
                /// The run-time parameter values of this instance (in the order of `PARAMETERS`).
                pub fn values(&self) -> &[f64; NP] {
                    &self.values
                }
            }
        }
    }

    /// `spin_matrices(c)`: the five spin matrices (zero- and first-order linearisations at
    /// constant spin, docs/physics.md §7) as a `const fn` of the coefficients.
    fn spin_matrices_fn(&self) -> TokenStream {
        let (spec, eom) = (self.spec, self.eom);
        let polys = super::kane::spin_matrix_polys(
            spec,
            super::kane::DeriveOptions {
                outputs: false,
                named_coefficients: true,
                ..Default::default()
            },
            Some(eom),
        );
        let mut g = super::expr::Graph::new();
        let mut names = Vec::new();
        for (k, (c, s)) in eom.coefficients.iter().enumerate() {
            assert_eq!(
                *s as usize, k,
                "run-time coefficients are the first symbols"
            );
            g.new_symbol(&c.name(spec));
            let n = ident(&c.name(spec));
            names.push(quote!(#n));
        }
        let ids: Vec<super::expr::Id> = polys
            .matrices
            .iter()
            .flatten()
            .map(|p| g.from_poly_horner(p))
            .collect();
        let prog = const_program(Program::build(&g, &ids));
        let mut loads = TokenStream::new();
        for s in prog.inputs() {
            let (n, k) = (&names[s as usize], index(s as usize));
            loads.extend(quote!(let #n = c[#k];));
        }
        let nn = polys.nd * polys.nd;
        let arrays = ["mass", "gyroscopic", "stiffness", "spin_zero", "spin_first"];
        let segs: Vec<(syn::Ident, usize)> = arrays.iter().map(|a| (ident(a), nn)).collect();
        let body = const_body(&prog, &names, &segs);
        let decls: Vec<syn::Ident> = arrays.iter().map(|a| ident(a)).collect();
        // An array the program never writes (the gyroscopic matrix of a mode set without
        // stretch modes) is declared without `mut`: `unused_mut` in a downstream crate.
        let lets: Vec<TokenStream> = (0..arrays.len())
            .map(|k| {
                let (d, range) = (&decls[k], k * nn..(k + 1) * nn);
                if prog.outputs.iter().any(|(s, _)| range.contains(s)) {
                    quote!(let mut #d = [0.0f64; ND * ND];)
                } else {
                    quote!(let #d = [0.0f64; ND * ND];)
                }
            })
            .collect();
        let c = if prog.inputs().is_empty() {
            quote!(_c)
        } else {
            quote!(c)
        };
        let nd = index(polys.nd);
        quote! {
            /// Number of deformation coordinates.
            const ND: usize = #nd;
            /// The spin matrices (zero- and first-order linearisations at constant spin) from
            /// the coefficients: mass, gyroscopic, stiffness, zero-order and first-order spin
            /// stiffness (column-major ND × ND).
            const fn spin_matrices(#c: &[f64; NC]) -> [[f64; ND * ND]; 5] {
                #(#lets)*
                #loads
                #body
                [#(#decls),*]
            }
        }
    }

    /// `NG`, the `GAIN_TERMS_<i>` tables and `gains(k)` (the gains from the compounds: the
    /// inverse of the constant matrix the acceleration reads, times the compounded
    /// coefficients), and whether the model has gains.
    fn gain_items(&self) -> (TokenStream, bool) {
        let eom = self.eom;
        let ng: usize = eom.gains.iter().map(|b| b.rows * b.cols).sum();
        let ngl = index(ng);
        let mut items = quote! {
            /// Number of gains (run-time matrix products the acceleration reads).
            const NG: usize = #ngl;
        };
        let Some(inv) = &eom.runtime_inverse else {
            return (items, false);
        };
        let nb = (inv.block.len() as f64).sqrt() as usize;
        let nbl = index(nb);
        // The inverted matrix from the compounds: a program over compound symbols.
        let mut g = super::expr::Graph::new();
        let mut names = Vec::new();
        for j in 0..eom.compounds.len() {
            g.new_symbol(&format!("k{j}"));
            let j = index(j);
            names.push(quote!(k[#j]));
        }
        let compound_of = |s: Sym| match eom.symbols[s as usize] {
            SymbolKind::Compound(j) => j as Sym,
            ref k => unreachable!("the inverted matrix reads compounds only, not {k:?}"),
        };
        let ids: Vec<super::expr::Id> = inv
            .block
            .iter()
            .map(|p| {
                let mut q = super::expr::Poly::zero();
                for (m, &v) in &p.terms {
                    q.add_term(m.iter().map(|&(s, e)| (compound_of(s), e)).collect(), v);
                }
                g.from_poly_horner(&q)
            })
            .collect();
        let prog = const_program(Program::build(&g, &ids));
        let body = const_body(&prog, &names, &[(ident("m"), nb * nb)]);
        let mut fill = TokenStream::new();
        for (b, block) in eom.gains.iter().enumerate() {
            let name = format_ident!("GAIN_TERMS_{}", b);
            let len = index(block.terms.len());
            let rows: Vec<TokenStream> = block
                .terms
                .iter()
                .map(|&(j, k, c, comp)| {
                    let (j, k, c) = (index(j), index(k), float(c));
                    let comp = if comp == kanegen_core::gains::NO_COMPOUND {
                        quote!(kanegen_runtime::gains::NO_COMPOUND)
                    } else {
                        let i = index(comp);
                        quote!(#i)
                    };
                    quote!((#j, #k, #c, #comp))
                })
                .collect();
            let doc = format!(
                " Block {b} of the gains: ({rows} rows) × ({cols} basis monomials), terms (row, monomial, number, compound).",
                rows = block.rows,
                cols = block.cols
            );
            items.extend(quote! {
                #[doc = #doc]
                const #name: [(usize, usize, f64, usize); #len] = [#(#rows),*];
            });
            let (r, c, first) = (index(block.rows), index(block.cols), index(block.first));
            let pn = index(block.rows * block.cols);
            fill.extend(quote! {
                kanegen_runtime::gains::gains_into(#r, #c, &#name, k, &t, &mut [0.0f64; #pn], &mut g, #first);
            });
        }
        let what = match inv.kind {
            RuntimeInverseKind::Mass => "M",
            RuntimeInverseKind::DeformationBlock => "the deformation block of M (free hub)",
        };
        let doc = format!(
            " The gains from the compounds: G = T P̂, T the inverse of {what} (constant, {nb} × {nb}); `None` when it is singular."
        );
        items.extend(quote! {
            #[doc = #doc]
            const fn gains(k: &[f64; NK]) -> Option<[f64; NG]> {
                let mut m = [0.0f64; #nbl * #nbl];
                #body
                let (mut work, mut t) = ([0.0f64; #nbl * #nbl], [0.0f64; #nbl * #nbl]);
                if !kanegen_runtime::coef::invert(&m, #nbl, &mut work, &mut t) {
                    return None;
                }
                let mut g = [0.0f64; NG];
                #fill
                Some(g)
            }
        });
        (items, true)
    }

    /// `outputs` and the items it needs: symbolic for few transverse modes, otherwise
    /// quadrature from static tables (the plan's [`plan::Outputs`]).
    fn outputs(&self) -> (TokenStream, TokenStream) {
        if self.plan.outputs == plan::Outputs::Symbolic {
            (
                outputs_method(self.eom, &self.names, &self.progs.outputs),
                TokenStream::new(),
            )
        } else {
            let t = super::tables::emit_table_outputs(self.spec, self.eom);
            (t.method, t.items)
        }
    }
}

/// The `SpinMatrices` value borrowing the five `SPIN_*` statics.
fn spin_matrices_value() -> TokenStream {
    quote! {
        kanegen_runtime::SpinMatrices {
            nd: ND,
            mass: std::borrow::Cow::Borrowed(&SPIN_MASS),
            gyroscopic: std::borrow::Cow::Borrowed(&SPIN_GYROSCOPIC),
            stiffness: std::borrow::Cow::Borrowed(&SPIN_STIFFNESS),
            spin_zero: std::borrow::Cow::Borrowed(&SPIN_ZERO),
            spin_first: std::borrow::Cow::Borrowed(&SPIN_FIRST),
        }
    }
}

/// A spin-matrix literal: dense when mostly nonzero, otherwise a const block that writes
/// only the nonzero entries (a [100, 1] model's five 100 × 100 spin matrices are mostly
/// zero).
fn matrix_literal(v: &[f64]) -> TokenStream {
    let nonzero = v.iter().filter(|x| **x != 0.0).count();
    if nonzero == 0 {
        quote!([0.0f64; ND * ND])
    } else if 4 * nonzero >= v.len() {
        let vals = v.iter().map(|&x| float(x));
        quote!([#(#vals),*])
    } else {
        let sets = v
            .iter()
            .enumerate()
            .filter(|(_, x)| **x != 0.0)
            .map(|(i, &x)| {
                let (i, x) = (index(i), float(x));
                quote!(a[#i] = #x;)
            });
        quote!({
            let mut a = [0.0f64; ND * ND];
            #(#sets)*
            a
        })
    }
}

/// `text` with `// comments[k]` appended to the line that ends element k of the array that
/// the line starting (after indentation) with `opener` opens — or, with `nested`, the first
/// line `[` after it (the array a `const fn` returns). Elements are the lines at the array's
/// indentation + 4 through the next line ending in `,`. When the count of elements is not
/// the count of comments the text is returned as it is (a test checks that every table of
/// the project's models is annotated).
pub(crate) fn annotate_array(
    text: String,
    opener: &str,
    nested: bool,
    comments: &[String],
) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let indent = |l: &str| l.len() - l.trim_start().len();
    let Some(mut open) = lines
        .iter()
        .position(|l| l.trim_start().starts_with(opener))
    else {
        return text;
    };
    if nested {
        match lines[open..].iter().position(|l| l.trim() == "[") {
            Some(k) => open += k,
            None => return text,
        }
    }
    let base = indent(lines[open]);
    let mut ends = Vec::new();
    let mut k = open + 1;
    while k < lines.len() {
        let l = lines[k];
        if indent(l) == base && l.trim_start().starts_with(']') {
            break;
        }
        if indent(l) > base && l.trim_end().ends_with(',') {
            ends.push(k);
        }
        k += 1;
    }
    if ends.len() != comments.len() {
        return text;
    }
    let mut out: Vec<String> = lines.iter().map(|l| (*l).to_owned()).collect();
    for (&e, c) in ends.iter().zip(comments) {
        out[e].push_str(" // ");
        out[e].push_str(c);
    }
    let mut joined = out.join("\n");
    if text.ends_with('\n') {
        joined.push('\n');
    }
    joined
}

/// COO tables of polynomials that are affine in (q, u) with hub-monomial coefficients.
fn linear_table(eom: &EquationsOfMotion, polys: &[super::expr::Poly], name: &str) -> TokenStream {
    use std::collections::BTreeMap;
    type Parts = (Vec<(u32, f64)>, Vec<(u32, u32, f64)>, Vec<(u32, u32, f64)>);
    let mut hubs: BTreeMap<(u8, u8), Parts> = BTreeMap::new();
    for (r, p) in polys.iter().enumerate() {
        for (m, &c) in &p.terms {
            let (mut a, mut b, mut state) = (0u8, 0u8, None);
            for &(s, e) in m {
                if s == eom.omega {
                    a = e as u8;
                } else if s == eom.omega_dot {
                    b = e as u8;
                } else {
                    assert!(
                        e == 1 && state.is_none(),
                        "linear table of a nonlinear polynomial"
                    );
                    state = Some(s);
                }
            }
            let entry = hubs.entry((a, b)).or_default();
            let r = r as u32;
            match state.map(|s| &eom.symbols[s as usize]) {
                None => entry.0.push((r, c)),
                Some(SymbolKind::Coordinate(i)) => entry.1.push((r, *i as u32, c)),
                Some(SymbolKind::Speed(i)) => entry.2.push((r, *i as u32, c)),
                Some(k) => panic!("unexpected symbol {k:?} in a linear table"),
            }
        }
    }
    let lit = |v: u32| proc_macro2::Literal::u32_unsuffixed(v);
    let terms = hubs.iter().map(|(&(a, b), (c, q, u))| {
        let a = proc_macro2::Literal::u8_unsuffixed(a);
        let b = proc_macro2::Literal::u8_unsuffixed(b);
        let c = c.iter().map(|&(r, v)| {
            let (r, v) = (lit(r), float(v));
            quote!((#r, #v))
        });
        let coo = |e: &Vec<(u32, u32, f64)>| {
            e.iter()
                .map(|&(r, k, v)| {
                    let (r, k, v) = (lit(r), lit(k), float(v));
                    quote!((#r, #k, #v))
                })
                .collect::<Vec<_>>()
        };
        // Column-major order: consecutive entries update different rows, so the
        // accumulations are independent (row order chains every update of a row through
        // memory: 2.4 ns per entry at 100 modes, against 0.5 ns unrolled).
        let by_column = |e: &Vec<(u32, u32, f64)>| {
            let mut e = e.clone();
            e.sort_by_key(|&(r, k, _)| (k, r));
            e
        };
        let nn = eom.dof * eom.dof;
        let (q, q_dense) = if 4 * q.len() > nn {
            let mut dense = vec![0.0; nn];
            for &(r, k, v) in q.iter() {
                dense[r as usize + k as usize * eom.dof] += v;
            }
            let vals = dense.into_iter().map(float);
            (Vec::new(), quote!(&[#(#vals),*]))
        } else {
            (coo(&by_column(q)), quote!(&[]))
        };
        let u = coo(&by_column(u));
        quote! {
            kanegen_runtime::linear_tables::HubTerm {
                omega: #a,
                omega_dot: #b,
                constant: std::borrow::Cow::Borrowed(&[#(#c),*]),
                q: std::borrow::Cow::Borrowed(&[#(#q),*]),
                q_dense: std::borrow::Cow::Borrowed(#q_dense),
                u: std::borrow::Cow::Borrowed(&[#(#u),*]),
            }
        }
    });
    let id = format_ident!("{}", name);
    let n = index(eom.dof);
    quote! {
        static #id: kanegen_runtime::linear_tables::LinearTable = kanegen_runtime::linear_tables::LinearTable {
            len: #n,
            terms: std::borrow::Cow::Borrowed(&[#(#terms),*]),
        };
    }
}

/// The registry module that `build.rs` writes beside the models: one `pub mod` per
/// model including its file from `OUT_DIR`, and `MODELS`, sorted by name.
///
/// `parameterised[i]`: model `names[i]` has run-time parameters, so its registry entry is
/// its `MODEL` instance (at the file's values) rather than the unit struct `Model`.
pub fn emit_registry(names: &[String], parameterised: &[bool]) -> String {
    let mods: Vec<syn::Ident> = names.iter().map(|n| ident(n)).collect();
    let entries: Vec<TokenStream> = mods
        .iter()
        .zip(parameterised)
        .map(|(m, &p)| {
            if p {
                quote!(&#m::MODEL)
            } else {
                quote!(&#m::Model)
            }
        })
        .collect();
    let files: Vec<String> = names.iter().map(|n| format!("/{n}.rs")).collect();
    let docs: Vec<String> = names
        .iter()
        .map(|n| format!(" The model `{n}`, generated from its file in `models/`."))
        .collect();
    let tokens = quote! {
        #(
            #[doc = #docs]
            #[allow(clippy::approx_constant, clippy::excessive_precision, clippy::unreadable_literal)]
            pub mod #mods {
                include!(concat!(env!("OUT_DIR"), #files));
            }
        )*

        /// Every compiled model, sorted by name.
        pub static MODELS: &[&dyn kanegen_runtime::Model] = &[#(#entries),*];
    };
    let file: syn::File = match syn::parse2(tokens) {
        Ok(f) => f,
        Err(e) => panic!("emitter produced an invalid registry: {e}"),
    };
    format!(
        "// @generated by kanegen-codegen (registry of models/*.toml) — do not edit\n\n{}",
        prettyplease::unparse(&file)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn float_literals_round_trip_and_stay_short() {
        for v in [
            0.5,
            1.0,
            1e-20,
            123456.789,
            7.0e10,
            2.0f64.sqrt(),
            1e300,
            5e-324,
        ] {
            let t = float(v).to_string();
            let s = t.trim_end_matches("f64");
            let back: f64 = s.parse().unwrap();
            assert_eq!(back, v, "{t}");
            assert!(t.len() <= 26, "{t}");
        }
        assert_eq!(float(-2.5).to_string(), "- 2.5f64");
        assert_eq!(float(1e-20).to_string(), "1e-20f64");
        assert_eq!(float(3.0).to_string(), "3.0f64");
    }

    #[test]
    fn ident_accepts_snake_case_only() {
        assert_eq!(ident("q_transverse_1_1").to_string(), "q_transverse_1_1");
        assert!(std::panic::catch_unwind(|| ident("Bad-Name")).is_err());
        assert!(std::panic::catch_unwind(|| ident("1abc")).is_err());
        assert!(std::panic::catch_unwind(|| ident("")).is_err());
    }
}
