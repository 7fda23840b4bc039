//! The distillation loss against a hand computation: the student's squared error over the
//! teacher's spread about each channel's mean.
use mcmot::train::distill_loss::{masked_unexplained_variance, unexplained_variance};
use tch::{Kind, Tensor};

#[test]
fn the_loss_is_the_unexplained_share_of_the_teachers_variance() {
    // Two channels, one sample, a 1×2 map. Channel 0: teacher [1, 3] (mean 2), channel 1:
    // teacher [0, 4] (mean 2); spread (1 + 1) + (4 + 4) = 10.
    let teacher = Tensor::from_slice(&[1.0f32, 3.0, 0.0, 4.0]).view([1, 2, 1, 2]);
    // Errors 1, 0, -2, 1: squared sum 6.
    let student = Tensor::from_slice(&[2.0f32, 3.0, -2.0, 5.0]).view([1, 2, 1, 2]);
    let loss = unexplained_variance(&student, &teacher).double_value(&[]);
    assert!((loss - 0.6).abs() < 1e-6, "{loss}");
}

#[test]
fn the_teacher_scores_zero_and_its_channel_means_one() {
    let teacher = Tensor::randn([3, 4, 5, 6], (Kind::Float, tch::Device::Cpu));
    let exact = unexplained_variance(&teacher, &teacher).double_value(&[]);
    assert!(exact.abs() < 1e-9, "{exact}");
    let means = teacher
        .mean_dim([0i64, 2, 3].as_slice(), true, None)
        .expand_as(&teacher);
    let mean_only = unexplained_variance(&means, &teacher).double_value(&[]);
    assert!((mean_only - 1.0).abs() < 1e-5, "{mean_only}");
}

#[test]
fn only_the_student_gets_a_gradient() {
    let teacher =
        Tensor::randn([1, 2, 3, 3], (Kind::Float, tch::Device::Cpu)).set_requires_grad(true);
    let student =
        Tensor::zeros([1, 2, 3, 3], (Kind::Float, tch::Device::Cpu)).set_requires_grad(true);
    unexplained_variance(&student, &teacher).backward();
    assert!(student.grad().defined());
    assert!(!teacher.grad().defined());
}

#[test]
fn the_masked_loss_counts_only_the_kept_positions() {
    // A 1×3 map, the last position masked out. Channel 0: teacher [1, 3, 100] → kept [1, 3]
    // (mean 2, spread 2); channel 1: teacher [0, 4, -50] → kept [0, 4] (mean 2, spread 8).
    let teacher = Tensor::from_slice(&[1.0f32, 3.0, 100.0, 0.0, 4.0, -50.0]).view([1, 2, 1, 3]);
    // Kept errors 1, 0, -2, 1 (squared sum 6); the masked ones are huge and must not count.
    let student = Tensor::from_slice(&[2.0f32, 3.0, 0.0, -2.0, 5.0, 0.0]).view([1, 2, 1, 3]);
    let mask = Tensor::from_slice(&[1.0f32, 1.0, 0.0]).view([1, 1, 1, 3]);
    let loss = masked_unexplained_variance(&student, &teacher, &mask).double_value(&[]);
    assert!((loss - 0.6).abs() < 1e-6, "{loss}");
}

#[test]
fn an_all_ones_mask_is_the_plain_loss() {
    let options = (Kind::Float, tch::Device::Cpu);
    let teacher = Tensor::randn([2, 3, 4, 5], options);
    let student = Tensor::randn([2, 3, 4, 5], options);
    let plain = unexplained_variance(&student, &teacher).double_value(&[]);
    let masked =
        masked_unexplained_variance(&student, &teacher, &Tensor::ones([2, 1, 4, 5], options))
            .double_value(&[]);
    assert!((plain - masked).abs() < 1e-5, "{plain} {masked}");
}
