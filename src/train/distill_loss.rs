//! The distillation loss: the share of the teacher's feature variance the student does not
//! reproduce, Σ(s − t)² / Σ(t − t̄_c)², with t̄_c each channel's mean over the batch and the
//! map. 0 is the teacher exactly; 1 is no better than each channel's mean. A plain MSE has
//! the scale of the teacher's features, which says nothing on its own.
use tch::Tensor;

/// `student` and `teacher` [N, C, h, w]; the teacher carries no gradient.
pub fn unexplained_variance(student: &Tensor, teacher: &Tensor) -> Tensor {
    let teacher = teacher.detach();
    let channel_mean = teacher.mean_dim([0i64, 2, 3].as_slice(), true, None);
    let spread = (&teacher - channel_mean).square().sum(None);
    (student - &teacher).square().sum(None) / spread.clamp_min(1e-12)
}
