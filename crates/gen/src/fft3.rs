//! In-place 3D complex FFT of an x-fastest `[nx, ny, nz]` array: rustfft along x, then
//! y, then z, lines in parallel.

use rayon::prelude::*;
use rustfft::{num_complex::Complex32, FftDirection, FftPlanner};
use voltrace_core::GridError;

/// Transforms `data` (length nx*ny*nz, x fastest) forward or inverse, unnormalised. A
/// zero side is a [`GridError::ZeroSize`], another length a
/// [`GridError::LengthMismatch`]; `data` is then left as it was.
pub fn fft3(
    data: &mut [Complex32],
    dims: [usize; 3],
    direction: FftDirection,
) -> Result<(), GridError> {
    let [nx, ny, nz] = dims;
    if dims.contains(&0) {
        return Err(GridError::ZeroSize { dims });
    }
    let expected = nx
        .checked_mul(ny)
        .and_then(|n| n.checked_mul(nz))
        .unwrap_or(usize::MAX);
    if data.len() != expected {
        return Err(GridError::LengthMismatch {
            dims,
            expected,
            got: data.len(),
        });
    }
    let mut planner = FftPlanner::<f32>::new();
    // Along x: rows are contiguous.
    let fx = planner.plan_fft(nx, direction);
    data.par_chunks_mut(nx).for_each(|row| fx.process(row));
    // Along y: within each z slab, gather columns.
    let fy = planner.plan_fft(ny, direction);
    data.par_chunks_mut(nx * ny).for_each(|slab| {
        let mut line = vec![Complex32::default(); ny];
        for x in 0..nx {
            for y in 0..ny {
                line[y] = slab[y * nx + x];
            }
            fy.process(&mut line);
            for y in 0..ny {
                slab[y * nx + x] = line[y];
            }
        }
    });
    // Along z: gather each (x, y) line across slabs, a row of x at a time.
    let fz = planner.plan_fft(nz, direction);
    let slab = nx * ny;
    let lines: Vec<(usize, Vec<Complex32>)> = (0..ny)
        .into_par_iter()
        .flat_map_iter(|y| {
            let data = &*data;
            let fz = &fz;
            (0..nx).map(move |x| {
                let mut line: Vec<Complex32> =
                    (0..nz).map(|z| data[z * slab + y * nx + x]).collect();
                fz.process(&mut line);
                (y * nx + x, line)
            })
        })
        .collect();
    for (xy, line) in lines {
        for (z, v) in line.into_iter().enumerate() {
            data[z * slab + xy] = v;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forward_then_inverse_is_identity_times_n() {
        let dims = [6, 5, 4];
        let n = 120;
        let orig: Vec<Complex32> = (0..n)
            .map(|i| Complex32::new((i as f32 * 0.37).sin(), (i as f32).cos()))
            .collect();
        let mut d = orig.clone();
        fft3(&mut d, dims, FftDirection::Forward).unwrap();
        fft3(&mut d, dims, FftDirection::Inverse).unwrap();
        for (a, b) in d.iter().zip(&orig) {
            assert!((a / n as f32 - b).norm() < 1e-5);
        }
    }

    #[test]
    fn a_plane_wave_lands_in_one_bin() {
        let dims = [8, 8, 8];
        let (kx, ky, kz) = (1usize, 2usize, 3usize);
        let mut d: Vec<Complex32> = (0..512)
            .map(|i| {
                let (x, y, z) = (i % 8, (i / 8) % 8, i / 64);
                let ph = 2.0 * std::f32::consts::PI * (kx * x + ky * y + kz * z) as f32 / 8.0;
                Complex32::new(ph.cos(), ph.sin())
            })
            .collect();
        fft3(&mut d, dims, FftDirection::Forward).unwrap();
        let peak = (kz * 8 + ky) * 8 + kx;
        assert!((d[peak].norm() - 512.0).abs() < 1e-2);
        assert!(d
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != peak)
            .all(|(_, v)| v.norm() < 1e-2));
    }

    #[test]
    fn a_wrong_length_or_zero_side_is_an_error() {
        let mut d = vec![Complex32::new(1.0, 0.0); 7];
        let e = fft3(&mut d, [2, 2, 2], FftDirection::Forward).unwrap_err();
        assert!(
            matches!(
                e,
                GridError::LengthMismatch {
                    expected: 8,
                    got: 7,
                    ..
                }
            ),
            "{e}"
        );
        assert!(matches!(
            fft3(&mut [], [0, 2, 2], FftDirection::Forward),
            Err(GridError::ZeroSize { .. })
        ));
        assert!(d.iter().all(|v| *v == Complex32::new(1.0, 0.0)));
    }
}
