//! Contract: a storyboard whose timeline would pass a day, or whose formation lies
//! below the ground, is refused while it is compiled, naming the step.
use super::*;
use crate::show::storyboard::Storyboard;

fn board(hold_s: f64, z: f64) -> Storyboard {
    let step = |name: &str| {
        format!(
            "[[steps]]\nkind = \"formation\"\nname = \"{name}\"\nhold_s = {hold_s}\n\
             [[steps.parts]]\nshape = \"line\"\nspacing_m = 5.0\ncenter = [0.0, 0.0, {z}]\n"
        )
    };
    let text = format!(
        "name = \"b\"\n[home]\nrows = 2\ncols = 2\nspacing_m = 4.0\n{}{}",
        step("a"),
        step("b")
    );
    Storyboard::from_toml(&text, "b.toml").expect("valid")
}

fn compiled(b: &Storyboard) -> Result<Design, DesignError> {
    compile(b, &FormationFiles::new(), Workers::Here, &mut |_, _| {})
}

/// Two holds of a day each: refused at the second step, before it is planned.
#[test]
fn a_show_longer_than_a_day_is_refused() {
    assert!(compiled(&board(10.0, 20.0)).is_ok());
    match compiled(&board(86_400.0, 20.0)) {
        Err(DesignError::Formation { field, message }) => {
            assert_eq!(field, "steps[1]");
            assert!(message.contains("86400"), "{message}");
        }
        other => panic!("{:?}", other.map(|d| d.show.duration_s)),
    }
}

/// A formation 50 m below the ground is refused naming the step and the height.
#[test]
fn a_formation_below_the_ground_is_refused() {
    match compiled(&board(1.0, -50.0)) {
        Err(DesignError::Formation { field, message }) => {
            assert_eq!(field, "steps[0]");
            assert!(message.contains("z = -50.000 m"), "{message}");
        }
        other => panic!("{:?}", other.map(|d| d.show.duration_s)),
    }
}

/// A home grid so tight that its layers would climb past the ceiling is refused,
/// naming `home.spacing_m`, the layers and the ceiling: before any layer is
/// computed when the spacing alone implies it, else once they are; a grid whose
/// layers fit designs and passes.
#[test]
fn a_home_grid_whose_layers_pass_the_ceiling_is_refused() {
    let text = |spacing: f64, takeoff: f64| {
        format!(
            "name = \"t\"\n[home]\nrows = 8\ncols = 8\nspacing_m = {spacing}\n\
             [takeoff]\naltitude_m = {takeoff}\n\
             [[steps]]\nkind = \"formation\"\nname = \"a\"\nhold_s = 1.0\n\
             [[steps.parts]]\nshape = \"grid\"\nrows = 8\ncols = 8\nspacing_m = 3.0\n\
             plane = \"xy\"\ncenter = [0.0, 0.0, 60.0]\n"
        )
    };
    // 0.25 m: the spacing alone implies all 64 drones in their own layers.
    let tightest = Storyboard::from_toml(&text(0.25, 40.0), "t.toml").expect("valid");
    match compiled(&tightest) {
        Err(DesignError::Formation { field, message }) => {
            assert_eq!(field, "home.spacing_m");
            assert!(message.contains("at least 64 layers"), "{message}");
            assert!(message.contains("ceiling at 150 m"), "{message}");
        }
        other => panic!("{:?}", other.map(|d| d.show.duration_s)),
    }
    // 0.5 m: at least 25 by the bound, 40 when coloured, up to 157 m.
    let tight = Storyboard::from_toml(&text(0.5, 40.0), "t.toml").expect("valid");
    match compiled(&tight) {
        Err(DesignError::Formation { field, message }) => {
            assert_eq!(field, "home.spacing_m");
            assert!(message.contains("in 40 layers"), "{message}");
            assert!(message.contains("z = 157.0 m"), "{message}");
        }
        other => panic!("{:?}", other.map(|d| d.show.duration_s)),
    }
    let fits = Storyboard::from_toml(&text(1.5, 10.0), "t.toml").expect("valid");
    let d = compiled(&fits).expect("designs");
    assert_eq!(d.entries[0].layers, Some(4));
    let report =
        crate::show::check::check(&d.show, &d.show.limits, 20.0, Workers::Here, &mut |_, _| {})
            .expect("check");
    assert!(report.passed(), "{report}");
}
