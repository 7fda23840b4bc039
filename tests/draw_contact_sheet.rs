//! `mcmot draw` and the contact sheet: boxes land on the people in every tile, titles name
//! the cameras, and datasets without images get a grey canvas.
mod common;

use common::{left_edge_drawn, mcmot, near};
use image::{Rgb, RgbImage};
use mcmot::dataset::Dataset;
use mcmot::geometry::BBox;
use mcmot::viz::{contact_sheet, id_colour, LabeledBox, Tile};

#[test]
fn tiles_are_scaled_with_their_boxes_and_titled() {
    let tile = |title: &str| Tile {
        title: title.into(),
        image: RgbImage::from_pixel(320, 180, Rgb([100, 100, 100])),
        boxes: vec![LabeledBox {
            bbox: BBox {
                x1: 40.0,
                y1: 60.0,
                x2: 80.0,
                y2: 160.0,
            },
            label: "7".into(),
            colour: id_colour(7),
        }],
        polylines: vec![],
    };
    let sheet = contact_sheet(&[tile("C1"), tile("C2"), tile("C3")], 160);
    // Two columns of 160 px and two rows of 90 px, with 4 px gaps.
    assert_eq!(sheet.dimensions(), (4 + 2 * 164, 4 + 2 * 94));
    // The third tile starts the second row; its box is drawn at half scale.
    let (left, top) = (4, 4 + 94);
    assert!(
        near(&sheet, left + 20, top + 55, id_colour(7)),
        "left edge of the box"
    );
    assert!(
        near(&sheet, left + 40, top + 55, id_colour(7)),
        "right edge of the box"
    );
    assert!(
        !near(&sheet, left + 30, top + 55, id_colour(7)),
        "inside of the box"
    );
    // The title is white text on black in the tile's corner.
    let title: Vec<Rgb<u8>> = (0..20)
        .flat_map(|x| (0..16).map(move |y| (x, y)))
        .map(|(x, y)| *sheet.get_pixel(left + x, top + y))
        .collect();
    assert!(title.contains(&Rgb([255, 255, 255])) && title.contains(&Rgb([0, 0, 0])));
}

#[test]
fn draws_synth_output_with_boxes_on_the_people() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let png = dir.path().join("sheet.png");
    let (data_arg, png_arg) = (data.to_str().unwrap(), png.to_str().unwrap());
    let synth = mcmot(&[
        "synth",
        "--out",
        data_arg,
        "--frames",
        "2",
        "--width",
        "160",
        "--height",
        "90",
        "--cameras",
        "C1,C5",
    ]);
    assert!(
        synth.status.success(),
        "{}",
        String::from_utf8_lossy(&synth.stderr)
    );
    let draw = mcmot(&[
        "draw",
        data_arg,
        "--frame",
        "5",
        "--out",
        png_arg,
        "--tile-width",
        "320",
    ]);
    assert!(
        draw.status.success(),
        "{}",
        String::from_utf8_lossy(&draw.stderr)
    );

    let sheet = image::open(&png).unwrap().to_rgb8();
    assert_eq!(sheet.dimensions(), (4 + 2 * 324, 4 + 180 + 4));
    let dataset = Dataset::open(&data, None).unwrap();
    let frame = dataset.frames.iter().find(|f| f.frame == 5).unwrap();
    let mut checked = 0;
    for (camera, left) in [(0usize, 4u32), (1, 4 + 324)] {
        // The largest box of each tile: its left edge, halfway down, is in the person's colour.
        let Some((id, bbox)) = frame
            .persons
            .iter()
            .filter_map(|p| Some((p.person_id, p.views[camera]?)))
            .max_by(|a, b| a.1.area().total_cmp(&b.1.area()))
        else {
            continue;
        };
        assert!(
            left_edge_drawn(&sheet, &bbox, left, id_colour(id)),
            "camera {camera}: box of person {id} not drawn"
        );
        checked += 1;
    }
    assert!(checked > 0);
}

#[test]
fn draws_multiviewx_on_grey_where_images_are_missing() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("mvx.png");
    let root = common::real_data().join("multiviewx");
    let scene = common::scene_config("multiviewx");
    let draw = mcmot(&[
        "draw",
        root.to_str().unwrap(),
        "--frame",
        "1",
        "--out",
        png.to_str().unwrap(),
        "--scene",
        scene.to_str().unwrap(),
        "--tile-width",
        "192",
    ]);
    let log = String::from_utf8_lossy(&draw.stderr);
    assert!(draw.status.success(), "{log}");
    assert!(log.contains("grey canvas"), "{log}");
    let sheet = image::open(&png).unwrap().to_rgb8();
    // Six 1920x1080 cameras: three columns, two rows of 108 px tiles.
    assert_eq!(sheet.dimensions(), (4 + 3 * 196, 4 + 2 * 112));
    let coloured = sheet
        .pixels()
        .filter(|p| p.0.iter().max() != p.0.iter().min())
        .count();
    assert!(
        coloured > 500,
        "boxes should be drawn ({coloured} coloured pixels)"
    );

    let missing = mcmot(&[
        "draw",
        root.to_str().unwrap(),
        "--frame",
        "999",
        "--out",
        png.to_str().unwrap(),
        "--scene",
        scene.to_str().unwrap(),
    ]);
    assert!(!missing.status.success());
    assert!(
        String::from_utf8_lossy(&missing.stderr).contains("`--frame`: no annotation for frame 999")
    );
}
