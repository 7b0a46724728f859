//! One moving-horizon solve as a least-squares problem in `Θ` for `levenberg_marquardt`: the
//! arrival cost's whitened residual stacked on the window's.

use levenberg_marquardt::LeastSquaresProblem;
use nalgebra::{storage::Owned, DMatrix, DVector, Dyn, Matrix2, U2};

use super::Mhe;
use crate::plane::V2;

/// One window's least-squares problem in `Θ`.
pub(super) struct Window<'m, 'a> {
    pub(super) mhe: &'m Mhe<'a>,
    pub(super) samples: &'m [(f64, [f64; 6])],
    /// `Lᵀ` with `L Lᵀ = F_a`: the arrival cost's whitening.
    pub(super) arrival: Matrix2<f64>,
    pub(super) theta: V2,
    pub(super) at: Option<(DVector<f64>, DMatrix<f64>)>,
    pub(super) evaluations: usize,
}

impl Window<'_, '_> {
    pub(super) fn evaluate(&mut self) {
        self.evaluations += 1;
        self.at = self.mhe.solve_residuals(&self.theta, self.samples).map(|(r, j, _, _)| {
            let m = r.len() + 2;
            let arrival = self.arrival * (self.theta - self.mhe.m_a);
            let mut rr = DVector::zeros(m);
            let mut jj = DMatrix::zeros(m, 2);
            rr[0] = arrival.x;
            rr[1] = arrival.y;
            jj.view_mut((0, 0), (2, 2)).copy_from(&self.arrival);
            rr.rows_mut(2, r.len()).copy_from(&r);
            jj.view_mut((2, 0), (r.len(), 2)).copy_from(&j);
            (rr, jj)
        });
    }
}

impl LeastSquaresProblem<f64, Dyn, U2> for Window<'_, '_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U2>;
    type ParameterStorage = Owned<f64, U2>;

    fn set_params(&mut self, x: &nalgebra::Vector2<f64>) {
        self.theta = *x;
        self.evaluate();
    }

    fn params(&self) -> nalgebra::Vector2<f64> {
        self.theta
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.at.as_ref().map(|(r, _)| r.clone())
    }

    fn jacobian(&self) -> Option<nalgebra::OMatrix<f64, Dyn, U2>> {
        self.at
            .as_ref()
            .map(|(_, j)| nalgebra::OMatrix::<f64, Dyn, U2>::from_column_slice(j.as_slice()))
    }
}
