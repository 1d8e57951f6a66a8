//! The damped pseudoinverse and the task-space integration step
//! q' = J#(rhs) + (I − J#J) w used by every planner here: `rhs` the task
//! velocity wanted (e.g. y_d' + k_p e), `w` a residual moving the robot in
//! the null space of the task.

use nalgebra::{DMatrix, DVector};

/// J# = Jᵀ (J Jᵀ + λ² I)⁻¹ for an m × n Jacobian (m ≤ n); λ = 0 gives the
/// Moore–Penrose pseudoinverse of a full-row-rank J. `None` when J Jᵀ + λ²I
/// is singular.
pub fn damped_pseudoinverse(j: &DMatrix<f64>, damping: f64) -> Option<DMatrix<f64>> {
    let m = j.nrows();
    let gram = j * j.transpose() + DMatrix::identity(m, m) * (damping * damping);
    let inverse = gram.cholesky()?.inverse();
    Some(j.transpose() * inverse)
}

/// q' = J#(rhs) + (I − J#J) w: the task part and the null-space part.
/// `None` when the pseudoinverse does not exist.
pub fn task_step(
    j: &DMatrix<f64>,
    rhs: &DVector<f64>,
    residual: &DVector<f64>,
    damping: f64,
) -> Option<DVector<f64>> {
    let pinv = damped_pseudoinverse(j, damping)?;
    let task = &pinv * rhs;
    let null = residual - &pinv * (j * residual);
    Some(task + null)
}

/// The null-space projector I − J#J.
pub fn null_space_projector(j: &DMatrix<f64>, damping: f64) -> Option<DMatrix<f64>> {
    let n = j.ncols();
    Some(DMatrix::identity(n, n) - damped_pseudoinverse(j, damping)? * j)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn jacobian() -> DMatrix<f64> {
        DMatrix::from_row_slice(
            3,
            7,
            &[
                0.3, -0.1, 0.5, 0.2, 0.0, 0.7, -0.4, //
                0.1, 0.8, -0.2, 0.4, 0.6, 0.0, 0.3, //
                -0.5, 0.2, 0.1, 0.9, -0.3, 0.2, 0.6,
            ],
        )
    }

    #[test]
    fn the_step_gives_exactly_the_asked_task_velocity() {
        let j = jacobian();
        let rhs = DVector::from_vec(vec![0.2, -0.1, 0.05]);
        let w = DVector::from_vec(vec![1.0, -2.0, 0.5, 0.3, 0.0, 0.7, -1.1]);
        let qd = task_step(&j, &rhs, &w, 0.0).unwrap();
        assert!((&j * &qd - &rhs).norm() < 1e-12);
        // The residual only moves the robot in the null space.
        let null = null_space_projector(&j, 0.0).unwrap() * &w;
        assert!((&j * &null).norm() < 1e-12);
        assert!(
            (&qd - (task_step(&j, &rhs, &DVector::zeros(7), 0.0).unwrap() + null)).norm() < 1e-12
        );
    }

    #[test]
    fn the_pseudoinverse_is_moore_penroses() {
        let j = jacobian();
        let p = damped_pseudoinverse(&j, 0.0).unwrap();
        // J J# J = J, J# J J# = J#, both products symmetric.
        assert!((&j * &p * &j - &j).norm() < 1e-12);
        assert!((&p * &j * &p - &p).norm() < 1e-12);
        let (jp, pj) = (&j * &p, &p * &j);
        assert!((&jp - jp.transpose()).norm() < 1e-12 && (&pj - pj.transpose()).norm() < 1e-12);
        // Damping trades accuracy for bounded steps near singularities.
        let damped = damped_pseudoinverse(&j, 0.1).unwrap();
        assert!(damped.norm() < p.norm());
    }
}
