//! `hand_orientation doctor`: proves the installation works, with measurements.
//!
//! Each check prints one line; any failure makes the command exit non-zero, naming the check.

use std::path::Path;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use estimator_core::crop::{crop, mirror_crop};
use estimator_core::{geometry, CropBox, DepthData, DepthImage, DepthWindow, PinholeCamera};
use hand_synth::assets;
use nalgebra::{Point2, Point3, Vector3};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Fail when libtorch's sgemm is slower than this (reference BLAS manages ≈ 5 GFLOP/s).
    #[arg(long, default_value_t = 20.0)]
    min_gflops: f64,
}

/// One check: what it found, or why it failed.
type Check = fn(&Args) -> Result<String>;

pub fn run(args: &Args) -> Result<()> {
    let checks: [(&str, Check); 4] = [
        ("libtorch + BLAS", check_libtorch),
        ("ROS 1", check_ros),
        ("hand mesh", check_mesh),
        ("preprocessing", check_preprocessing),
    ];
    let mut failed = Vec::new();
    for (name, check) in checks {
        match check(args) {
            Ok(summary) => println!("ok    {name:<16} {summary}"),
            Err(e) => {
                println!("FAIL  {name:<16} {e:#}");
                failed.push(name);
            }
        }
    }
    if !failed.is_empty() {
        bail!("{} check(s) failed: {}", failed.len(), failed.join(", "));
    }
    println!("all checks passed");
    Ok(())
}

/// The GFLOP/s of each of `reps` 1024² single-precision products through libtorch (its BLAS,
/// with its own threads), after one warm-up product.
pub fn sgemm_rates(reps: usize) -> Result<Vec<f64>> {
    let n = 1024i64;
    let opts = (tch::Kind::Float, tch::Device::Cpu);
    let a = tch::Tensor::f_randn(&[n, n], opts)?;
    let b = tch::Tensor::f_randn(&[n, n], opts)?;
    let _warm = a.f_matmul(&b)?;
    (0..reps)
        .map(|_| {
            let start = Instant::now();
            let _c = a.f_matmul(&b)?;
            Ok(2.0 * (n as f64).powi(3) / start.elapsed().as_secs_f64() / 1e9)
        })
        .collect()
}

/// Times 1024² single-precision matrix products: OpenBLAS reaches ~70–80 GFLOP/s on this 2-core
/// machine, libtorch's reference-BLAS fallback ~5.
fn check_libtorch(args: &Args) -> Result<String> {
    let rates = sgemm_rates(10)?;
    // the rate over all products together (their harmonic mean)
    let gflops = rates.len() as f64 / rates.iter().map(|r| 1.0 / r).sum::<f64>();
    let threads = tch::get_num_threads();
    if gflops < args.min_gflops {
        bail!(
            "sgemm {gflops:.1} GFLOP/s < {} — is libopenblas0-pthread installed? (update-alternatives --display libblas.so.3-x86_64-linux-gnu)",
            args.min_gflops
        );
    }
    // what libgomp read at load time: `hand_orientation` restarts itself with PASSIVE unless set
    let policy = std::env::var("OMP_WAIT_POLICY").unwrap_or_default();
    let policy = if policy.is_empty() {
        "libgomp's default"
    } else {
        &policy
    };
    Ok(format!(
        "sgemm {gflops:.0} GFLOP/s (1024², OpenBLAS threads; libtorch intra-op threads: {threads}; OpenMP wait policy: {policy})"
    ))
}

fn check_ros(_: &Args) -> Result<String> {
    let roscore = which("roscore").context("roscore not on PATH (Debian package ros-core-dev)")?;
    for msg in [
        "sensor_msgs/msg/Image.msg",
        "tf2_msgs/msg/TFMessage.msg",
        "visualization_msgs/msg/MarkerArray.msg",
    ] {
        let path = Path::new("/usr/share").join(msg);
        if !path.exists() {
            bail!(
                "{} missing (ROS message packages not installed)",
                path.display()
            );
        }
    }
    Ok(format!(
        "roscore at {}, sensor_msgs / tf2_msgs / visualization_msgs present",
        roscore.display()
    ))
}

fn check_mesh(_: &Args) -> Result<String> {
    let version = assets::glb_version(assets::HAND_MESH_GLB)
        .context("embedded hand mesh is not a glTF binary")?;
    Ok(format!(
        "WebXR generic hand, glTF {version}, {} bytes embedded",
        assets::HAND_MESH_GLB.len()
    ))
}

/// The whole preprocessing chain on a rendered 8 cm plate at 1.5 m, seen from the tracker's
/// guess 3 cm off: project, metric crop, mirror, depth window. Checks what must hold.
fn check_preprocessing(_: &Args) -> Result<String> {
    let camera = PinholeCamera::xtion_vga();
    let plate_center = Point3::new(0.2, -0.1, 1.5);
    let side_m = 0.08;
    let mut mm = Vec::with_capacity((camera.width * camera.height) as usize);
    for y in 0..camera.height {
        for x in 0..camera.width {
            let p = camera.unproject(&Point2::new(f64::from(x), f64::from(y)), plate_center.z);
            let on = (p.x - plate_center.x).abs() < side_m / 2.0
                && (p.y - plate_center.y).abs() < side_m / 2.0;
            mm.push(if on { 1500 } else { 2500 });
        }
    }
    let depth = DepthImage::new(camera.width, camera.height, DepthData::Millimetres(mm))?;
    let guess = plate_center + Vector3::new(0.03, 0.0, 0.0);
    let pixel = camera.project(&guess)?;
    let crop_box = CropBox::metric(&camera, pixel, 0.24, guess.z)?;
    let mut input = crop(&depth.view(), &crop_box);
    mirror_crop(&mut input);
    DepthWindow::THESIS_POSE.apply(&mut input, 1.5);
    let hand = input.iter().filter(|&&v| v < 1.0).count();
    let expected = (side_m / 0.24f64).powi(2) * estimator_core::CROP_LEN as f64;
    if (hand as f64 - expected).abs() > 0.15 * expected {
        bail!("plate covers {hand} crop pixels, expected ≈ {expected:.0}");
    }
    let ray_deg = geometry::camera_from_ray(&camera, &pixel)
        .angle()
        .to_degrees();
    Ok(format!(
        "metric crop {:.0} px → 64², plate {hand} px (expected {expected:.0}), ray {ray_deg:.1}° off axis",
        crop_box.size_px.x
    ))
}

fn which(program: &str) -> Option<std::path::PathBuf> {
    std::env::var_os("PATH")?
        .to_str()?
        .split(':')
        .map(|dir| Path::new(dir).join(program))
        .find(|p| p.is_file())
}
