//! The shipped demo mesh is exactly the procedural pebble, so it can always be regenerated.
// End-to-end test code: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used)]

#[test]
fn data_pebble_is_the_procedural_pebble_bit_for_bit() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/pebble.ply");
    let shipped = cubist_io::read_mesh(&path).expect("data/pebble.ply reads");
    assert_eq!(
        shipped,
        cubist_mesh::shapes::pebble(5),
        "regenerate with `cargo run -p cubist --example make_demo_mesh`"
    );
}
