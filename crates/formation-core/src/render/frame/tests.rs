use super::*;
use crate::render::scene::{Disc, Link};

fn map() -> Map {
    // 20 m x 10 m at 0.5 m/cell; an obstacle column at x = 13..13.5 m (origin -2, 1).
    let (w, h) = (40, 20);
    let mut cells = vec![MapCell::Free; w * h];
    for cy in 0..h {
        cells[cy * w + 30] = MapCell::Occupied;
    }
    cells[0] = MapCell::Unknown;
    Map { width: w, height: h, resolution: 0.5, origin: [-2.0, 1.0], cells }
}

fn scene() -> Scene {
    let leader = Disc::body([3.0, 6.0], 0.5, 0.0);
    let follower = Disc::body([8.0, 4.0], 0.5, 0.0);
    Scene {
        time: 1.5,
        leader,
        leader_is_body: true,
        followers: vec![follower],
        links: vec![Link { a: leader.center, b: follower.center, kind: LinkKind::Leader }],
        sonar: vec![],
        leader_path: vec![],
        goal: None,
    }
}

fn at(r: &Renderer, img: &RgbImage, p: [f64; 2]) -> [u8; 3] {
    let q = r.to_pixel(p);
    img.get_pixel(q[0] as u32, q[1] as u32).0
}

/// Whether a pixel next to `p`'s takes `colour` exactly (thin lines are anti-aliased: the
/// pixels their centre line crosses are fully covered, those beside it partly).
fn near(r: &Renderer, img: &RgbImage, p: [f64; 2], colour: [u8; 3]) -> bool {
    let q = r.to_pixel(p);
    (-1..=1)
        .any(|dy| (-1..=1).any(|dx| img.get_pixel((q[0] as i64 + dx) as u32, (q[1] as i64 + dy) as u32).0 == colour))
}

#[test]
fn robots_and_map_land_where_the_world_says() {
    let r = Renderer::new(&map(), &Frame::with_width(1200));
    assert_eq!(r.size().0, 1200);
    let img = r.draw(&scene(), &Tracks::default());
    assert_eq!(at(&r, &img, [3.0, 6.0]), pal::LEADER);
    assert_eq!(at(&r, &img, [8.0, 4.0]), pal::FOLLOWER);
    assert_eq!(at(&r, &img, [13.25, 5.0]), pal::OBSTACLE);
    assert_eq!(at(&r, &img, [-1.75, 1.25]), pal::UNKNOWN);
    assert_eq!(at(&r, &img, [10.0, 9.0]), pal::FREE);
    // Halfway along the leader link.
    assert!(near(&r, &img, [5.5, 5.0], pal::LEADER_LINK));
    // The axes keep the map's aspect: 20 m wide and 10 m tall.
    let [x0, y0] = r.to_pixel([-2.0, 11.0]);
    let [x1, y1] = r.to_pixel([18.0, 1.0]);
    assert!(((x1 - x0) / (y1 - y0) - 2.0).abs() < 1e-6);
    assert!(x0 > 10.0 && x1 < 1200.0 && y1 < f64::from(r.size().1), "margins hold the labels");
}

#[test]
fn discs_are_anti_aliased() {
    let r = Renderer::new(&map(), &Frame { layers: Layers::parse("grid").unwrap(), ..Frame::with_width(800) });
    let img = r.draw(&scene(), &Tracks::default());
    // Along a row through the follower's centre, its rim passes through many levels.
    let [cx, cy] = r.to_pixel([8.0, 4.0]);
    let rpx = 0.5 * (r.to_pixel([9.0, 4.0])[0] - cx);
    let mut levels = std::collections::BTreeSet::new();
    for y in (cy - rpx - 2.0) as u32..=(cy + rpx + 2.0) as u32 {
        for x in (cx - rpx - 2.0) as u32..=(cx + rpx + 2.0) as u32 {
            levels.insert(img.get_pixel(x, y).0);
        }
    }
    assert!(levels.len() > 10, "{} colours on the disc and its edge", levels.len());
}

#[test]
fn thin_walls_survive_downscaling() {
    let mut m = map();
    // 0.01 m a cell: 2000 x 1000 cells drawn 80 px wide; one column of cells is a wall.
    let (w, h) = (2000, 1000);
    m.cells = vec![MapCell::Free; w * h];
    for cy in 0..h {
        m.cells[cy * w + 1501] = MapCell::Occupied;
    }
    (m.width, m.height, m.resolution) = (w, h, 0.01);
    let frame = Frame { layers: Layers::parse("grid").unwrap(), ..Frame::with_width(120) };
    let r = Renderer::new(&m, &frame);
    let img = r.draw(&Scene { followers: vec![], links: vec![], ..scene() }, &Tracks::default());
    let y = r.to_pixel([0.0, 6.0])[1] as u32;
    let dark = (0..img.width()).filter(|&x| img.get_pixel(x, y).0 == pal::OBSTACLE).count();
    assert!(dark >= 1, "the wall vanished");
}

#[test]
fn ticks_are_round_and_cover_the_range() {
    assert_eq!(nice_step(8.0), 10.0);
    assert_eq!(nice_step(2.5), 5.0);
    assert_eq!(nice_step(1.0), 1.0);
    assert!((nice_step(0.37) - 0.5).abs() < 1e-12);
    let t = ticks(-2.0, 18.0, 5.0);
    let labels: Vec<&str> = t.iter().map(|(_, s)| s.as_str()).collect();
    assert_eq!(labels, ["0", "5", "10", "15"]);
    let t = ticks(0.0, 1.0, 4.0);
    assert_eq!(t.iter().map(|(_, s)| s.as_str()).collect::<Vec<_>>(), ["0.0", "0.5", "1.0"]);
    let t = ticks(0.0, 1.0, 6.0);
    assert_eq!(t.iter().map(|(_, s)| s.as_str()).collect::<Vec<_>>(), ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
    assert_eq!(ticks(-0.3, 0.3, 3.0).iter().map(|(_, s)| s.as_str()).collect::<Vec<_>>(), ["-0.2", "0.0", "0.2"]);
}

#[test]
fn the_svg_has_numeric_ticks_on_both_axes_and_the_legend_names_what_is_drawn() {
    let mut s = scene();
    s.goal = Some(([10.0, 5.0], 1.0));
    let mut frame = Frame { title: Some("ξ = 0.4, κ = 2".into()), ..Frame::with_width(600) };
    frame.shows.include(&s);
    let svg = Renderer::new(&map(), &frame).svg(&s, &Tracks::default());
    assert!(svg.starts_with("<?xml") && svg.contains("version=\"1.1\"") && svg.ends_with("</svg>\n"));
    let texts = |class: &str| -> Vec<String> {
        svg.lines()
            .filter(|l| l.starts_with("<text") && l.contains(&format!("class=\"{class}\"")))
            .map(|l| l[l.find('>').unwrap() + 1..l.rfind("</text>").unwrap()].to_string())
            .collect()
    };
    for axis in ["tick-label-x", "tick-label-y"] {
        let labels = texts(axis);
        assert!(labels.len() >= 2, "{axis}: {labels:?}");
        assert!(labels.iter().all(|l| l.parse::<f64>().is_ok()), "{axis}: {labels:?}");
    }
    assert_eq!(texts("title"), ["ξ = 0.4, κ = 2"]);
    assert_eq!(texts("time"), ["t = 1.5 s"]);
    let legend = texts("legend");
    for name in ["leader", "follower", "link", "leader link", "track", "leader track", "goal"] {
        assert!(legend.iter().any(|l| l == name), "legend lacks {name}: {legend:?}");
    }
    assert!(!legend.iter().any(|l| l == "sonar"), "no echoes, no sonar entry");
}

#[test]
fn differential_robots_have_one_heading_mark_each_and_their_hp() {
    let mut s = scene();
    for (d, heading) in [(&mut s.leader, 0.5), (&mut s.followers[0], -2.0)] {
        d.differential = true;
        d.heading = heading;
        d.hp = [d.center[0] + 0.2 * heading.cos(), d.center[1] + 0.2 * heading.sin()];
    }
    let r = Renderer::new(&map(), &Frame::with_width(800));
    let svg = r.svg(&s, &Tracks::default());
    assert_eq!(svg.matches("class=\"heading\"").count(), 2);
    assert_eq!(svg.matches("class=\"hp\"").count(), 2);
    // The mark runs from the centre along the heading: its far end is a rim pixel in the
    // outline colour.
    let img = r.draw(&s, &Tracks::default());
    let f = &s.followers[0];
    let near_tip = [f.center[0] + 0.4 * f.heading.cos(), f.center[1] + 0.4 * f.heading.sin()];
    assert_eq!(at(&r, &img, near_tip), pal::FOLLOWER_EDGE);
}

#[test]
fn a_view_crops_and_layers_switch_parts_off() {
    let frame = Frame { view: Some([2.0, 10.0, 3.0, 7.0]), ..Frame::with_width(400) };
    let r = Renderer::new(&map(), &frame);
    assert_eq!(r.view(), [2.0, 10.0, 3.0, 7.0]);
    let img = r.draw(&scene(), &Tracks::default());
    assert_eq!(at(&r, &img, [8.0, 4.0]), pal::FOLLOWER);
    // The obstacle column at 13 m is outside the view: no black in the axes.
    let [x0, y0] = r.to_pixel([2.0, 7.0]);
    let [x1, y1] = r.to_pixel([10.0, 3.0]);
    let inside = (y0 as u32 + 2..y1 as u32 - 2).flat_map(|y| (x0 as u32 + 2..x1 as u32 - 2).map(move |x| (x, y)));
    assert!(inside.clone().all(|(x, y)| img.get_pixel(x, y).0 != pal::OBSTACLE));
    // Without links, the link's pixel is free space.
    let no_links = Frame { layers: Layers { links: false, ..Layers::default() }, ..frame };
    let r2 = Renderer::new(&map(), &no_links);
    assert_eq!(at(&r2, &r2.draw(&scene(), &Tracks::default()), [5.5, 5.0]), pal::FREE);
    assert!(Layers::parse("tracks,links").unwrap().links);
    let err = Layers::parse("tracks,robots").unwrap_err();
    assert!(err.contains("`robots`") && err.contains("grid"), "{err}");
    // The map spans [-2, 18] x [1, 11]: the margin stops at its edges.
    assert_eq!(fit([0.0, 4.0, 3.0, 4.0], &map()), [-1.0, 5.0, 2.0, 5.0]);
    assert_eq!(fit([-1.5, 4.0, 1.5, 2.0], &map()), [-2.0, 5.0, 1.0, 3.0]);
    assert!(!valid_view(&[1.0, 1.0, 0.0, 1.0]) && !valid_view(&[0.0, f64::NAN, 0.0, 1.0]));
}

#[test]
fn test08_robots_show_in_their_colours_at_their_positions() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/thesis/test08.toml");
    let mut sim = crate::load(&path, &[]).unwrap();
    let mut tracks = Tracks::new(0.0);
    for _ in 0..100 {
        tracks.record(&sim);
        sim.step();
    }
    tracks.record(&sim);
    let mut frame = Frame::with_width(1200);
    let img = render_png(&sim, &tracks, &frame);
    frame.shows.include(&Scene::from_simulation(&sim));
    let r = Renderer::new(&Map::from_world(sim.world()), &frame);
    assert_eq!(img.dimensions(), r.size());
    assert_eq!(at(&r, &img, sim.leader_position()), pal::LEADER);
    let followers = &sim.positions()[1..];
    assert_eq!(followers.len(), 4);
    for &p in followers {
        assert_eq!(at(&r, &img, p), pal::FOLLOWER, "follower at {p:?}");
    }
    for colour in [pal::LINK, pal::LEADER_LINK, pal::OBSTACLE, pal::TEXT] {
        assert!(img.pixels().any(|p| p.0 == colour), "no {colour:?} pixel");
    }
}

#[test]
fn png_bytes_decode_to_the_same_image() {
    let img = Renderer::new(&map(), &Frame::with_width(100)).draw(&scene(), &Tracks::default());
    let bytes = encode_png(&img).unwrap();
    let back = image::load_from_memory(&bytes).unwrap().to_rgb8();
    assert_eq!(back, img);
}

#[test]
fn more_groups_than_colours_name_the_groups_each_colour_stands_for() {
    let mut s = scene();
    s.followers = (0..10).map(|g| Disc { group: g, ..Disc::body([g as f64, 3.0], 0.2, 0.0) }).collect();
    let mut frame = Frame::with_width(800);
    frame.shows.include(&s);
    assert_eq!(frame.shows.groups, 10);
    let svg = Renderer::new(&map(), &frame).svg(&s, &Tracks::default());
    assert!(svg.contains(">groups 1, 8, …</text>") && svg.contains(">groups 7, 14, …</text>"));
    assert!(!svg.contains(">group 1</text>") && !svg.contains(">groups 8,"));
    // Group 8 is drawn in group 1's colours.
    let fill = |g: u32| format!("fill=\"{}\"", pal::hex(pal::group(g).0));
    assert_eq!(fill(7), fill(0));
}

#[test]
fn map_rectangles_cover_exactly_the_occupied_cells() {
    // A map of scattered obstacles and unknown cells: painted rectangles, crisp, must cover
    // each occupied cell's centre and no free one's.
    let (w, h) = (37, 23);
    let cells: Vec<MapCell> = (0..w * h)
        .map(|i| match (i * 7919) % 11 {
            0 | 3 | 4 => MapCell::Occupied,
            7 => MapCell::Unknown,
            _ => MapCell::Free,
        })
        .collect();
    let m = Map { width: w, height: h, resolution: 1.0, origin: [0.0, 0.0], cells };
    let r =
        Renderer::new(&m, &Frame { layers: Layers::parse("grid,legend").unwrap(), ..Frame::with_width(37 * 20 + 80) });
    let empty = Scene { followers: vec![], links: vec![], leader_is_body: false, ..scene() };
    let img = r.draw(&empty, &Tracks::default());
    for cy in 0..h {
        for cx in 0..w {
            let p = [cx as f64 + 0.5, cy as f64 + 0.5];
            if (p[0] - empty.leader.center[0]).abs() < 2.0 && (p[1] - empty.leader.center[1]).abs() < 2.0 {
                continue; // the virtual leader's cross
            }
            let want = match m.cell(cx, cy) {
                MapCell::Occupied => pal::OBSTACLE,
                MapCell::Unknown => pal::UNKNOWN,
                MapCell::Free => pal::FREE,
            };
            assert_eq!(at(&r, &img, p), want, "cell ({cx}, {cy})");
        }
    }
}

/// The time label fits the room the legend keeps for it, however long the run (it ran into
/// the legend's first entry from 10 000 s on).
#[test]
fn the_time_label_keeps_to_its_room_in_the_legend() {
    let f = font();
    assert_eq!(time_label(1.5), "t = 1.5 s");
    assert_eq!(time_label(9999.9), "t = 9999.9 s");
    assert_eq!(time_label(12_345.6), "t = 1.2e4 s");
    for t in [0.0, 9999.94, 9999.96, 1e4, 123_456.7, 3e10, 1e300, f64::MAX] {
        let label = time_label(t);
        assert!(f.width(&label, 12.0) <= f.width(TIME_TEMPLATE, 12.0), "{label}");
    }
}
