//! Proves libtorch (Debian's 1.13.1 through tch 0.10.3) links and trains on this machine.

use tch::nn::{self, Module, OptimizerConfig};
use tch::{Device, Kind, Tensor};

#[test]
fn a_tiny_conv_net_runs_forward_and_one_backward_step_on_the_cpu() {
    tch::manual_seed(7);
    let vs = nn::VarStore::new(Device::Cpu);
    let root = vs.root();
    let net = nn::seq()
        .add(nn::conv2d(
            &root / "conv",
            1,
            4,
            5,
            nn::ConvConfig {
                padding: 2,
                ..Default::default()
            },
        ))
        .add_fn(|x| x.relu().max_pool2d_default(2))
        .add_fn(|x| x.flat_view())
        .add(nn::linear(&root / "fc", 4 * 32 * 32, 3, Default::default()));
    let input = Tensor::f_rand(&[8, 1, 64, 64], (Kind::Float, Device::Cpu)).unwrap();
    let target = Tensor::f_zeros(&[8, 3], (Kind::Float, Device::Cpu)).unwrap();

    let output = net.forward(&input);
    assert_eq!(output.size(), [8, 3]);

    let mut opt = nn::Sgd::default().build(&vs, 1e-3).unwrap();
    let loss_before = output.mse_loss(&target, tch::Reduction::Mean);
    opt.backward_step(&loss_before);
    let loss_after = net.forward(&input).mse_loss(&target, tch::Reduction::Mean);
    let (before, after) = (loss_before.double_value(&[]), loss_after.double_value(&[]));
    assert!(before.is_finite() && after.is_finite());
    assert!(
        after < before,
        "one SGD step towards zero must lower the loss: {before} → {after}"
    );
}
