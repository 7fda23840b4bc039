//! The association heads' losses (src/train/association_loss.rs): the motion target against a
//! hand computation, and the contrastive and identity terms rewarding embeddings that keep
//! one person together and two apart.
use mcmot::geometry::Area;
use mcmot::model::bev::BevGrid;
use mcmot::train::association_loss::{
    contrastive_loss, identity_loss, motion_loss, motion_targets,
};
use tch::{Kind, Tensor};

/// 10 m × 6 m at 0.5 m cells: 20 × 12 cells.
fn grid() -> BevGrid {
    BevGrid::new(Area::new(0.0, 10.0, 0.0, 6.0), 0.5)
}

#[test]
fn the_motion_target_is_each_persons_offset_to_their_earlier_position_in_cells() {
    // Person 1 walks from (4.0 m, 3.3 m) to (5.0 m, 3.0 m): 1 m back in x is 2 cells, 0.3 m
    // in y is 0.6 cells. Person 2 is new (no target), person 3 has left.
    let now = [(1, [0.5, 0.5, 0.5, 0.5]), (2, [0.2, 0.2, 0.5, 0.5])];
    let then = [(3, [0.9, 0.9, 0.5, 0.5]), (1, [0.4, 0.55, 0.5, 0.5])];
    let (points, offsets) = motion_targets(&now, &then, &grid());
    assert_eq!(points.size(), [1, 2]);
    let points: Vec<f32> = Vec::try_from(points.flatten(0, -1)).unwrap();
    let offsets: Vec<f32> = Vec::try_from(offsets.flatten(0, -1)).unwrap();
    assert_eq!(points, [0.5, 0.5]);
    assert!(
        (offsets[0] - -2.0).abs() < 1e-5 && (offsets[1] - 0.6).abs() < 1e-5,
        "{offsets:?}"
    );

    // A map that predicts exactly the target everywhere has no loss; one cell off costs one.
    let exact = Tensor::from_slice(&[-2.0f32, 0.6])
        .view([2, 1, 1])
        .expand([2, 12, 20], false)
        .contiguous();
    let (points, offsets) = motion_targets(&now, &then, &grid());
    let zero = motion_loss(&exact, &grid(), &points, &offsets).unwrap();
    assert!(zero.double_value(&[]) < 1e-6);
    let off = motion_loss(&(&exact + 1.0), &grid(), &points, &offsets).unwrap();
    assert!((off.double_value(&[]) - 1.0).abs() < 1e-5);
    assert!(motion_targets(&now, &[], &grid()).0.size()[0] == 0);
}

fn unit(rows: &[[f32; 3]]) -> Tensor {
    let t = Tensor::from_slice(&rows.concat()).view([rows.len() as i64, 3]);
    let norm = t.norm_scalaropt_dim(2.0, [-1], true);
    t / norm
}

#[test]
fn the_contrastive_term_is_low_when_each_person_embeds_alike_in_both_renders() {
    let first = unit(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
    let ids = [7, 8, 9];
    // The second render lists the same people in another order.
    let same = unit(&[[0.0, 0.0, 1.0], [0.9, 0.1, 0.0], [0.1, 0.9, 0.0]]);
    let swapped = unit(&[[0.0, 0.0, 1.0], [0.1, 0.9, 0.0], [0.9, 0.1, 0.0]]);
    let other_ids = [9, 7, 8];
    let kept = contrastive_loss(&first, &ids, &same, &other_ids, 0.1)
        .unwrap()
        .double_value(&[]);
    let mixed = contrastive_loss(&first, &ids, &swapped, &other_ids, 0.1)
        .unwrap()
        .double_value(&[]);
    assert!(kept < 0.1 && mixed > 5.0, "kept {kept}, mixed {mixed}");
    // Fewer than two people in both renders: nothing to contrast.
    assert!(contrastive_loss(&first, &ids, &same.narrow(0, 0, 1), &[9], 0.1).is_none());
}

#[test]
fn the_identity_term_is_pytorchs_cross_entropy_of_scaled_cosines() {
    let embeddings = unit(&[[1.0, 0.2, 0.0], [0.0, 1.0, 0.3]]);
    let weights = Tensor::from_slice(&[2.0f32, 0.0, 0.0, 0.0, 3.0, 0.0]).view([2, 3]);
    let loss = identity_loss(&embeddings, &[0, 1], &weights, 16.0).double_value(&[]);
    let logits =
        embeddings.matmul(&unit(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]).transpose(0, 1)) * 16.0;
    let expected = logits
        .log_softmax(-1, Kind::Float)
        .gather(1, &Tensor::from_slice(&[0i64, 1]).view([2, 1]), false)
        .mean(Kind::Float)
        .double_value(&[]);
    assert!((loss + expected).abs() < 1e-5, "{loss} vs {}", -expected);
}
