//! The scalar the model's algorithms are generic over, and forward-mode dual
//! numbers over it.
//!
//! Every algorithm in `model` (kinematics, RNEA, CRBA) is written once for any
//! [`Real`]. Run with `f64` it gives values; run with [`Dual<f64>`] seeded along
//! a direction it gives the exact directional derivative (DESIGN §2: F_model,
//! ∂M/∂q); nested duals (`Dual<Dual<f64>>`, …) give second and third derivatives
//! (Christoffel derivatives, J̈q̇) with no finite-difference error.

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
}
