//! Leaf helpers of emission: identifiers and literals as tokens, shared by the emitter and
//! the output tables.

use proc_macro2::{Span, TokenStream};
use quote::quote;

/// An identifier from a name made of ASCII lower-case letters, digits and `_`, not
/// starting with a digit.
///
/// # Panics
/// On a name outside that alphabet: names are validated by [`crate::model`] and built by
/// the generator, so this is a bug, not a user error.
pub fn ident(name: &str) -> syn::Ident {
    let ok = !name.is_empty()
        && !name.starts_with(|c: char| c.is_ascii_digit())
        && name
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
    assert!(ok, "invalid identifier {name:?}");
    syn::Ident::new(name, Span::call_site())
}

/// The identifier of an enum variant of the runtime's vocabulary (`Order::First`,
/// `Method::Radau5`): its `Debug` name, which is CamelCase ASCII by construction.
///
/// # Panics
/// On a name outside `[A-Z][A-Za-z0-9]*` (a bug, not a user error).
pub fn variant(value: impl std::fmt::Debug) -> syn::Ident {
    let name = format!("{value:?}");
    let ok = name.starts_with(|c: char| c.is_ascii_uppercase())
        && name.chars().all(|c| c.is_ascii_alphanumeric());
    assert!(ok, "invalid variant name {name:?}");
    syn::Ident::new(&name, Span::call_site())
}

/// A float literal with the shortest representation that round-trips (plain or
/// exponent form, whichever is shorter), suffixed `f64`; negative values as `-lit`.
pub fn float(v: f64) -> TokenStream {
    assert!(v.is_finite(), "non-finite literal {v}");
    let a = v.abs();
    let plain = format!("{a}");
    let plain = if plain.contains('.') {
        plain
    } else {
        format!("{plain}.0")
    };
    let exp = format!("{a:e}");
    let text = if exp.len() < plain.len() { exp } else { plain };
    let lit = syn::LitFloat::new(&format!("{text}f64"), Span::call_site());
    if v.is_sign_negative() && v != 0.0 {
        quote!(-#lit)
    } else {
        quote!(#lit)
    }
}

/// An unsuffixed integer literal (indices and sizes).
pub fn index(i: usize) -> proc_macro2::Literal {
    proc_macro2::Literal::usize_unsuffixed(i)
}
