//! The scalar the model's algorithms are generic over, and forward-mode dual
//! numbers over it.
//!
//! Every algorithm in `model` (kinematics, RNEA, CRBA) is written once for any
//! [`Real`]. Run with `f64` it gives values; run with [`Dual<f64>`] seeded along
//! a direction it gives the exact directional derivative (DESIGN §2: F_model,
//! ∂M/∂q); nested duals (`Dual<Dual<f64>>`, …) give second and third derivatives
//! (Christoffel derivatives) with no finite-difference error. A
//! [`Taylor3`] carries a whole truncated Taylor polynomial instead (Taylor-mode
//! differentiation): one pass of an algorithm along a curve q(t) gives the
//! first three time derivatives at once, for the price of about 10 products
//! per product where three nested duals take 27 (the tool point's ṗ, p̈ and
//! known jerk, `Model::task_motion_into`).

use nalgebra::{ClosedAddAssign, ClosedDivAssign, ClosedMulAssign, ClosedSubAssign};
use num_traits::{One, Zero};
use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// A real scalar: `f64` or a (nested) dual number over it.
pub trait Real:
    nalgebra::Scalar
    + Copy
    + Debug
    + Zero
    + One
    + ClosedAddAssign
    + ClosedSubAssign
    + ClosedMulAssign
    + ClosedDivAssign
    + Neg<Output = Self>
{
    /// A constant (zero derivative parts).
    fn cst(x: f64) -> Self;
    /// The value part, all derivative parts dropped.
    fn re(&self) -> f64;
    /// sin, with its derivative parts (cos x · ẋ for a dual number).
    fn sin(self) -> Self;
    /// cos, with its derivative parts (−sin x · ẋ for a dual number).
    fn cos(self) -> Self;
    /// √x, with its derivative parts (ẋ / (2√x) for a dual number).
    fn sqrt(self) -> Self;
    /// (sin, cos) together, from one evaluation of the value's sine and
    /// cosine (the algorithms need both for every revolute joint).
    fn sin_cos(self) -> (Self, Self);
    /// self · k for a constant k: every part scaled, the same as
    /// `self * Self::cst(k)` without the products with the constant's zero
    /// derivative parts (the algorithms' model constants: inertias, axes, offsets).
    fn scale(self, k: f64) -> Self;
}

impl Real for f64 {
    fn cst(x: f64) -> Self {
        x
    }
    fn re(&self) -> f64 {
        *self
    }
    fn sin(self) -> Self {
        f64::sin(self)
    }
    fn cos(self) -> Self {
        f64::cos(self)
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    fn sin_cos(self) -> (Self, Self) {
        f64::sin_cos(self)
    }
    fn scale(self, k: f64) -> Self {
        self * k
    }
}

/// A dual number `re + eps·ε` with ε² = 0: f(a + bε) = f(a) + f'(a) b ε.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<T> {
    /// Value.
    pub re: T,
    /// Derivative along the seeded direction.
    pub eps: T,
}

impl<T: Real> Dual<T> {
    /// The dual number `re + eps·ε`.
    pub fn new(re: T, eps: T) -> Self {
        Dual { re, eps }
    }
    /// A variable: value `re`, derivative seed `eps`.
    pub fn var(re: T, eps: T) -> Self {
        Dual { re, eps }
    }
}

impl<T: Real> Zero for Dual<T> {
    fn zero() -> Self {
        Dual::new(T::zero(), T::zero())
    }
    fn is_zero(&self) -> bool {
        self.re.is_zero() && self.eps.is_zero()
    }
}

impl<T: Real> One for Dual<T> {
    fn one() -> Self {
        Dual::new(T::one(), T::zero())
    }
}

impl<T: Real> Add for Dual<T> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Dual::new(self.re + o.re, self.eps + o.eps)
    }
}
impl<T: Real> Sub for Dual<T> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Dual::new(self.re - o.re, self.eps - o.eps)
    }
}
impl<T: Real> Mul for Dual<T> {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        Dual::new(self.re * o.re, self.re * o.eps + self.eps * o.re)
    }
}
impl<T: Real> Div for Dual<T> {
    type Output = Self;
    fn div(self, o: Self) -> Self {
        let inv = T::one() / o.re;
        Dual::new(self.re * inv, (self.eps * o.re - self.re * o.eps) * inv * inv)
    }
}
impl<T: Real> Neg for Dual<T> {
    type Output = Self;
    fn neg(self) -> Self {
        Dual::new(-self.re, -self.eps)
    }
}
impl<T: Real> AddAssign for Dual<T> {
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl<T: Real> SubAssign for Dual<T> {
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}
impl<T: Real> MulAssign for Dual<T> {
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}
impl<T: Real> DivAssign for Dual<T> {
    fn div_assign(&mut self, o: Self) {
        *self = *self / o;
    }
}

impl<T: Real> Real for Dual<T> {
    fn cst(x: f64) -> Self {
        Dual::new(T::cst(x), T::zero())
    }
    fn re(&self) -> f64 {
        self.re.re()
    }
    fn sin(self) -> Self {
        Dual::new(self.re.sin(), self.eps * self.re.cos())
    }
    fn cos(self) -> Self {
        Dual::new(self.re.cos(), -(self.eps * self.re.sin()))
    }
    fn sqrt(self) -> Self {
        let r = self.re.sqrt();
        Dual::new(r, self.eps / (r + r))
    }
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.re.sin_cos();
        (Dual::new(s, self.eps * c), Dual::new(c, -(self.eps * s)))
    }
    fn scale(self, k: f64) -> Self {
        Dual::new(self.re.scale(k), self.eps.scale(k))
    }
}

/// A truncated Taylor polynomial x(t) = c₀ + c₁ t + c₂ t² + c₃ t³ (t → 0):
/// arithmetic on it is arithmetic on functions of t to third order, so
/// running an algorithm on q(t) = q + q̇ t + q̈ t²/2 gives f and its first
/// three time derivatives at t = 0 as c₀, c₁, 2c₂, 6c₃, exactly (no
/// truncation error below the third order, no finite differences).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Taylor3<T> {
    /// c₀ … c₃: the value and the k-th derivatives over k!.
    pub c: [T; 4],
}

impl<T: Real> Taylor3<T> {
    /// The polynomial with coefficients `c`.
    pub fn new(c: [T; 4]) -> Self {
        Taylor3 { c }
    }

    /// f, ḟ, f̈, f⃛ at t = 0: c₀, c₁, 2c₂, 6c₃.
    pub fn derivatives(&self) -> [T; 4] {
        let [c0, c1, c2, c3] = self.c;
        [c0, c1, c2 * T::cst(2.0), c3 * T::cst(6.0)]
    }
}

impl<T: Real> Zero for Taylor3<T> {
    fn zero() -> Self {
        Taylor3::new([T::zero(); 4])
    }
    fn is_zero(&self) -> bool {
        self.c.iter().all(|c| c.is_zero())
    }
}

impl<T: Real> One for Taylor3<T> {
    fn one() -> Self {
        Taylor3::new([T::one(), T::zero(), T::zero(), T::zero()])
    }
}

impl<T: Real> Add for Taylor3<T> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        let (a, b) = (self.c, o.c);
        Taylor3::new([a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]])
    }
}
impl<T: Real> Sub for Taylor3<T> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        let (a, b) = (self.c, o.c);
        Taylor3::new([a[0] - b[0], a[1] - b[1], a[2] - b[2], a[3] - b[3]])
    }
}
impl<T: Real> Mul for Taylor3<T> {
    type Output = Self;
    /// The Cauchy product, truncated after t³.
    fn mul(self, o: Self) -> Self {
        let (a, b) = (self.c, o.c);
        Taylor3::new([
            a[0] * b[0],
            a[0] * b[1] + a[1] * b[0],
            a[0] * b[2] + a[1] * b[1] + a[2] * b[0],
            a[0] * b[3] + a[1] * b[2] + a[2] * b[1] + a[3] * b[0],
        ])
    }
}
impl<T: Real> Div for Taylor3<T> {
    type Output = Self;
    /// c = a/b from b·c = a: c_k = (a_k − Σ_{j=1..k} b_j c_{k−j}) / b₀.
    fn div(self, o: Self) -> Self {
        let (a, b) = (self.c, o.c);
        let inv = T::one() / b[0];
        let c0 = a[0] * inv;
        let c1 = (a[1] - b[1] * c0) * inv;
        let c2 = (a[2] - b[1] * c1 - b[2] * c0) * inv;
        let c3 = (a[3] - b[1] * c2 - b[2] * c1 - b[3] * c0) * inv;
        Taylor3::new([c0, c1, c2, c3])
    }
}
impl<T: Real> Neg for Taylor3<T> {
    type Output = Self;
    fn neg(self) -> Self {
        let a = self.c;
        Taylor3::new([-a[0], -a[1], -a[2], -a[3]])
    }
}
impl<T: Real> AddAssign for Taylor3<T> {
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl<T: Real> SubAssign for Taylor3<T> {
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}
impl<T: Real> MulAssign for Taylor3<T> {
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}
impl<T: Real> DivAssign for Taylor3<T> {
    fn div_assign(&mut self, o: Self) {
        *self = *self / o;
    }
}

impl<T: Real> Real for Taylor3<T> {
    fn cst(x: f64) -> Self {
        Taylor3::new([T::cst(x), T::zero(), T::zero(), T::zero()])
    }
    fn re(&self) -> f64 {
        self.c[0].re()
    }
    fn sin(self) -> Self {
        self.sin_cos().0
    }
    fn cos(self) -> Self {
        self.sin_cos().1
    }
    /// With δ = c₁t + c₂t² + c₃t³:
    /// sin(c₀ + δ) = sin c₀ (1 − δ²/2) + cos c₀ (δ − δ³/6),
    /// cos(c₀ + δ) = cos c₀ (1 − δ²/2) − sin c₀ (δ − δ³/6).
    fn sin_cos(self) -> (Self, Self) {
        let [a0, a1, a2, a3] = self.c;
        let (s, c) = a0.sin_cos();
        let (half, sixth) = (T::cst(0.5), T::cst(1.0 / 6.0));
        let sin = Taylor3::new([
            s,
            c * a1,
            c * a2 - s * a1 * a1 * half,
            c * a3 - s * a1 * a2 - c * a1 * a1 * a1 * sixth,
        ]);
        let cos = Taylor3::new([
            c,
            -(s * a1),
            -(s * a2) - c * a1 * a1 * half,
            -(s * a3) - c * a1 * a2 + s * a1 * a1 * a1 * sixth,
        ]);
        (sin, cos)
    }
    /// r = √x from r² = x: 2 r₀ r_k = x_k − Σ_{0<i<k} r_i r_{k−i}.
    fn sqrt(self) -> Self {
        let [a0, a1, a2, a3] = self.c;
        let r0 = a0.sqrt();
        let inv = T::one() / (r0 + r0);
        let r1 = a1 * inv;
        let r2 = (a2 - r1 * r1) * inv;
        let r3 = (a3 - (r1 * r2 + r1 * r2)) * inv;
        Taylor3::new([r0, r1, r2, r3])
    }
    fn scale(self, k: f64) -> Self {
        Taylor3::new(self.c.map(|c| c.scale(k)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Derivatives of a composite function against closed forms.
    #[test]
    fn dual_derivatives_match_closed_forms() {
        let x = 0.7_f64;
        // f(x) = sin(x) cos(x) / (1 + x²) + sqrt(2 + x)
        let f = |x: Dual<f64>| x.sin() * x.cos() / (Dual::cst(1.0) + x * x) + (Dual::cst(2.0) + x).sqrt();
        let d = f(Dual::var(x, 1.0));
        let g = 1.0 + x * x;
        let expected = ((x.cos().powi(2) - x.sin().powi(2)) * g - x.sin() * x.cos() * 2.0 * x) / (g * g)
            + 0.5 / (2.0 + x).sqrt();
        assert!((d.eps - expected).abs() < 1e-14, "{} vs {}", d.eps, expected);
    }

    /// Nested duals give second derivatives: d²/dx² sin(x)·x = 2cos x − x sin x.
    #[test]
    fn nested_duals_give_second_derivative() {
        let x = 1.3_f64;
        let xx: Dual<Dual<f64>> = Dual::var(Dual::var(x, 1.0), Dual::var(1.0, 0.0));
        let y = xx.sin() * xx;
        assert!((y.eps.eps - (2.0 * x.cos() - x * x.sin())).abs() < 1e-14);
    }

    /// Taylor3 along x(t) = x₀ + t gives f, f′, f″, f‴ of a composite
    /// function of sin, cos, √, × and ÷, against their closed forms.
    #[test]
    fn taylor3_gives_three_derivatives_of_closed_forms() {
        let x0 = 0.7_f64;
        let x = Taylor3::new([x0, 1.0, 0.0, 0.0]);
        // f = sin x · √x: f' = cos x √x + sin x/(2√x), and so on by hand.
        let d = (x.sin() * x.sqrt()).derivatives();
        let (s, c, r) = (x0.sin(), x0.cos(), x0.sqrt());
        let f1 = c * r + s / (2.0 * r);
        let f2 = -s * r + c / r - s / (4.0 * r * r * r);
        let f3 = -c * r - 1.5 * s / r - 0.75 * c / (r * r * r) + 0.375 * s / (r * r * r * r * r);
        for (got, want) in d.iter().zip([s * r, f1, f2, f3]) {
            assert!((got - want).abs() < 1e-13, "{got} vs {want}");
        }
        // g = cos x / (1 + x²): against the nested-dual third derivative.
        let g3 = |x: Taylor3<f64>| x.cos() / (Taylor3::cst(1.0) + x * x);
        type D3 = Dual<Dual<Dual<f64>>>;
        let one = |a, b, c| -> D3 {
            Dual::new(
                Dual::new(Dual::new(x0, a), Dual::new(b, 0.0)),
                Dual::new(Dual::new(c, 0.0), Dual::new(0.0, 0.0)),
            )
        };
        let xd = one(1.0, 1.0, 1.0);
        let gd = xd.cos() / (D3::cst(1.0) + xd * xd);
        let d = g3(x).derivatives();
        assert!(
            (d[1] - gd.eps.re.re).abs() < 1e-13,
            "{} vs {}",
            d[1],
            gd.eps.re.re
        );
        assert!(
            (d[2] - gd.eps.eps.re).abs() < 1e-13,
            "{} vs {}",
            d[2],
            gd.eps.eps.re
        );
        assert!(
            (d[3] - gd.eps.eps.eps).abs() < 1e-12,
            "{} vs {}",
            d[3],
            gd.eps.eps.eps
        );
    }
}
