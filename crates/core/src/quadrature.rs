//! Gauss-Legendre quadrature: nodes and weights on [0, 1] for any order (Newton's
//! iteration on the Legendre polynomial P_n), and the integral of a function over an
//! interval with 64 nodes (exact for polynomials of degree 127).

/// Gauss-Legendre nodes and weights on [0, 1] (Newton iteration on P_n).
pub fn gauss_legendre_01(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut nodes = Vec::with_capacity(n);
    let mut weights = Vec::with_capacity(n);
    for i in 0..n {
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            let dx = p1 / dp;
            x -= dx;
            if dx.abs() < 1e-15 {
                break;
            }
        }
        nodes.push(0.5 * (x + 1.0));
        weights.push(1.0 / ((1.0 - x * x) * dp * dp));
    }
    (nodes, weights)
}

/// int_a^b f by Gauss-Legendre quadrature on 64 nodes.
pub fn integrate(f: impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    let (nodes, weights) = gauss_legendre_01(64);
    nodes
        .iter()
        .zip(&weights)
        .map(|(x, w)| w * f(a + (b - a) * x))
        .sum::<f64>()
        * (b - a)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polynomials_and_sines_integrate_exactly() {
        // Degree 2n - 1 is exact: int_0^1 x^7 = 1/8 with 4 nodes.
        let (x, w) = gauss_legendre_01(4);
        let s: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(7)).sum();
        assert!((s - 0.125).abs() < 1e-15, "{s}");
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert!((integrate(f64::sin, 0.0, std::f64::consts::PI) - 2.0).abs() < 1e-13);
        assert!((integrate(|x| x.powi(7), 0.0, 1.0) - 0.125).abs() < 1e-14);
    }
}
