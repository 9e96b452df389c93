//! The plant's drawing (`cohydra_core::model::drawing`) at many poses in one call, for animations.

use cohydra_core::Error;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2};
use nalgebra::Vector3;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::{arr1, guard, py_err, RsPlant};

/// The drawing at each row of `poses` (nt × 3: x, y, ψ): `joints` (nt × n × 4 × 2: base, joints 2
/// and 3, end effector), `cylinders` (nt × n_cyl × 2 × 2: the side-a and side-b ends),
/// `retracted` (n_cyl: each cylinder's length at x = 0) and `object` (nt × 4 × 2 corners), in m.
#[pyfunction]
fn plant_drawing<'py>(py: Python<'py>, plant: &RsPlant, poses: PyReadonlyArray2<'py, f64>) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let shape = poses.as_array().shape().to_vec();
        if shape[1] != 3 {
            return Err(py_err(Error::Shape { what: "poses (columns)".into(), got: shape[1], expected: 3 }));
        }
        let flat: Vec<f64> = poses.as_array().iter().copied().collect();
        let p = &plant.inner;
        let (n, nc, nt) = (p.n_robots(), p.n_cyl(), shape[0]);
        let (mut joints, mut cyl, mut obj): (Vec<f64>, Vec<f64>, Vec<f64>) = (Vec::with_capacity(nt * n * 8), Vec::with_capacity(nt * nc * 4), Vec::with_capacity(nt * 8));
        let mut retracted = vec![0.0; nc];
        py.detach(|| -> cohydra_core::Result<()> {
            for (k, row) in flat.chunks_exact(3).enumerate() {
                let d = p.drawing(&Vector3::new(row[0], row[1], row[2])).map_err(|e| Error::Simulation { t: f64::NAN, message: format!("pose {k} ({row:?}): {e}") })?;
                joints.extend(d.joints[..n].iter().flatten().flatten());
                cyl.extend(d.cylinders[..nc].iter().flatten().flatten());
                obj.extend(d.object.iter().flatten());
                retracted.copy_from_slice(&d.retracted[..nc]);
            }
            Ok(())
        })
        .map_err(py_err)?;
        let out = PyDict::new(py);
        out.set_item("joints", PyArray1::from_vec(py, joints).reshape([nt, n, 4, 2])?)?;
        out.set_item("cylinders", PyArray1::from_vec(py, cyl).reshape([nt, nc, 2, 2])?)?;
        out.set_item("object", PyArray1::from_vec(py, obj).reshape([nt, 4, 2])?)?;
        out.set_item("retracted", arr1(py, retracted))?;
        Ok(out)
    })
}

/// Register the functions of this file.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(plant_drawing, m)?)?;
    Ok(())
}
