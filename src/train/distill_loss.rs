//! The distillation loss: the share of the teacher's feature variance the student does not
//! reproduce, Σw(s − t)² / Σw(t − t̄_c)², with t̄_c each channel's w-weighted mean over the
//! batch and the map. 0 is the teacher exactly; 1 is no better than each channel's mean. A
//! plain MSE has the scale of the teacher's features, which says nothing on its own.
use tch::Tensor;

/// `student` and `teacher` [N, C, h, w], every position weighted alike; the teacher carries
/// no gradient.
pub fn unexplained_variance(student: &Tensor, teacher: &Tensor) -> Tensor {
    let teacher = teacher.detach();
    let channel_mean = teacher.mean_dim([0i64, 2, 3].as_slice(), true, None);
    let spread = (&teacher - channel_mean).square().sum(None);
    (student - &teacher).square().sum(None) / spread.clamp_min(1e-12)
}

/// The same share over the positions `mask` ([N, 1, h, w], 1 or 0) keeps: the samples the
/// lift reads, where a student's error reaches the detector.
pub fn masked_unexplained_variance(student: &Tensor, teacher: &Tensor, mask: &Tensor) -> Tensor {
    let teacher = teacher.detach();
    let dims = [0i64, 2, 3];
    let channels = mask
        .expand_as(&teacher)
        .sum_dim_intlist(dims.as_slice(), true, None)
        .clamp_min(1.0);
    let channel_mean = (&teacher * mask).sum_dim_intlist(dims.as_slice(), true, None) / channels;
    let spread = ((&teacher - channel_mean).square() * mask).sum(None);
    let error = ((student - &teacher).square() * mask).sum(None);
    error / spread.clamp_min(1e-12)
}
