//! The error of the LTI algebra (polynomials, transfer functions, state space).

use thiserror::Error;

/// Errors of the LTI algebra (polynomials, transfer functions, state space).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LtiError {
    /// A coefficient is NaN or infinite.
    #[error("{what}: coefficient {index} is {value}; every coefficient must be a finite number")]
    NotFinite { what: String, index: usize, value: f64 },
    /// The denominator is the zero polynomial.
    #[error("{what}: the denominator is zero; give at least one non-zero coefficient")]
    ZeroDenominator { what: String },
    /// The numerator degree exceeds the denominator degree, so no state-space realisation exists.
    #[error(
        "{what} is improper: numerator degree {num_degree} > denominator degree {den_degree}; \
         add poles so that the numerator degree is at most the denominator degree"
    )]
    Improper { what: String, num_degree: usize, den_degree: usize },
    /// A state vector of the wrong length was given to a simulation.
    #[error("state has {found} components; this system has {expected}")]
    WrongStateLength { expected: usize, found: usize },
    /// The roots of a polynomial could not be computed: its companion matrix overflows (the
    /// leading coefficient is tiny beside the others) or its eigenvalue iteration does not
    /// converge within the limit.
    #[error("the roots of a degree-{degree} polynomial could not be computed: its coefficients span too wide a range")]
    NoRoots { degree: usize },
    /// A time step or sample time that must be positive is not.
    #[error("{what} must be a positive finite number of seconds, got {value}")]
    BadTimeStep { what: String, value: f64 },
}
