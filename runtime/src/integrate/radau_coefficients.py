"""The data of the Radau IIA engine's tableaus (`radau_iia.rs`'s `Tableau`) for `radau.rs`
(s = 3), `radau9.rs` (s = 5) and the test-only `radau13.rs` (s = 7) from first
principles, in 60-digit arithmetic (mpmath, sympy):

    python3 runtime/src/integrate/radau_coefficients.py 5

- nodes c: the roots of d^(s-1)/dx^(s-1) [x^(s-1) (x - 1)^s] (Radau right, c_s = 1);
- A from the collocation conditions C(s): sum_j a_ij c_j^(k-1) = c_i^k / k;
- the eigenvalues of A^-1: the real gamma and the pairs alpha_k +- i beta_k (beta_1 > beta_2);
- T, normalised as Hairer's codes: the first column the real eigenvector (unit length),
  then for each pair the real and imaginary parts of the eigenvector of alpha - i beta
  scaled to a last component of 1, so that T^-1 A^-1 T = blockdiag(gamma, [[a, -b], [b, a]]);
- the error weights d = gamma e, e = (bhat - b)^T A^-1, of the embedded formula of order s
  with gamma_0 = 1/gamma: gamma_0 + sum bhat = 1, sum bhat_i c_i^(k-1) = 1/k (k = 2..s);
- beside them the per-order constants as radau.f sets them: NIT = 7 + floor(2.5 (s - 3))
  Newton iterations and the tolerance exponent EXPM = (s + 1)/(2s) (rtol' = 0.1 rtol^EXPM).

The printed digits agree with those of Hairer's radau5.f (s = 3) and radau.f (s = 5; for
s = 7 gamma, alpha, beta and DD compared).
"""

import sys

import mpmath as mp
from sympy import Poly, diff, symbols

mp.mp.dps = 60


def coefficients(s):
    x = symbols("x")
    p = Poly(diff(x ** (s - 1) * (x - 1) ** s, x, s - 1), x)
    roots = mp.polyroots([mp.mpf(int(c)) for c in p.all_coeffs()], maxsteps=200, extraprec=200)
    c = sorted(mp.re(r) for r in roots)
    c[-1] = mp.mpf(1)
    v = mp.matrix(s, s)
    for k in range(s):
        for j in range(s):
            v[k, j] = c[j] ** k
    a = mp.matrix(s, s)
    for i in range(s):
        row = mp.lu_solve(v, mp.matrix([c[i] ** (k + 1) / (k + 1) for k in range(s)]))
        for j in range(s):
            a[i, j] = row[j]
    ai = a**-1
    ev, er = mp.eig(ai)
    tiny = mp.mpf(10) ** -40
    real = [k for k in range(s) if abs(mp.im(ev[k])) < tiny]
    pairs = sorted((k for k in range(s) if mp.im(ev[k]) > tiny), key=lambda k: -mp.im(ev[k]))
    gamma = mp.re(ev[real[0]])
    t = mp.matrix(s, s)
    vr = er[:, real[0]]
    norm = mp.sqrt(sum(mp.re(vr[i]) ** 2 for i in range(s)))
    for i in range(s):
        t[i, 0] = mp.re(vr[i]) / norm
    ab = []
    for col, k in enumerate(pairs):
        w = [mp.conj(er[i, k]) / mp.conj(er[s - 1, k]) for i in range(s)]
        for i in range(s):
            t[i, 1 + 2 * col] = mp.re(w[i])
            t[i, 2 + 2 * col] = mp.im(w[i])
        ab.append((mp.re(ev[k]), mp.im(ev[k])))
    ti = t**-1
    g0 = 1 / gamma
    rhs = mp.matrix([mp.mpf(1) / (k + 1) - (g0 if k == 0 else 0) for k in range(s)])
    bhat = mp.lu_solve(v, rhs)
    b = [a[s - 1, j] for j in range(s)]
    e = [sum((bhat[i] - b[i]) * ai[i, j] for i in range(s)) for j in range(s)]
    dd = [gamma * ej for ej in e]
    # Check: T^-1 A^-1 T block-diagonal.
    lam = ti * ai * t
    off = max(
        abs(lam[i, j])
        for i in range(s)
        for j in range(s)
        if not (i == j or (i >= 1 and j >= 1 and (i - 1) // 2 == (j - 1) // 2))
    )
    assert off < mp.mpf(10) ** -50, off
    return c, a, t, ti, gamma, ab, dd


def main():
    s = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    c, a, t, ti, gamma, ab, dd = coefficients(s)

    def f(v):
        return mp.nstr(v, 21, min_fixed=-1, max_fixed=1)

    def row(vals):
        return "[" + ", ".join(f(v) for v in vals) + "]"

    print("C =", row(c))
    for name, m in (("A", a), ("T", t), ("TI", ti)):
        print(name, "=")
        for i in range(s):
            print("   ", row([m[i, j] for j in range(s)]))
    print("GAMMA =", f(gamma))
    print("ALPHA =", row([x for x, _ in ab]))
    print("BETA =", row([y for _, y in ab]))
    print("DD =", row(dd))
    print("NIT =", 7 + (5 * (s - 3)) // 2)
    print("EXPM =", f(mp.mpf(s + 1) / (2 * s)))


if __name__ == "__main__":
    main()
