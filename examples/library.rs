//! Using whitted as a library: build a scene in code, render it into an image buffer,
//! read a pixel, and write the image. Run with `cargo run --release --example library`.

use whitted::prelude::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut desc = SceneDesc::default();
    desc.render.width = 400;
    desc.render.height = 300;
    desc.render.samples = 4;
    desc.render.background = Color::new(0.05, 0.05, 0.1);
    desc.camera = CameraDesc {
        position: Vec3::new(0.0, 1.5, -6.0),
        look_at: Vec3::new(0.0, 0.8, 0.0),
        ..CameraDesc::default()
    };

    let floor = desc.add_material(Material {
        pattern: Pattern::new(
            PatternKind::Checker,
            [Color::splat(0.9), Color::splat(0.2)],
            1.0,
        ),
        specular: 0.0,
        ..Material::default()
    });
    let glass = desc.add_material(Material {
        ambient: 0.0,
        diffuse: 0.05,
        transmission: 0.9,
        ior: 1.5,
        ..Material::default()
    });
    let gold = desc.add_material(Material {
        reflection: 0.3,
        ..Material::colored(Color::new(0.9, 0.6, 0.1))
    });
    desc.add_object(Plane::new(Vec3::ZERO, Vec3::Y), floor);
    desc.add_object(Sphere::new(Vec3::new(-1.1, 1.0, 0.0), 1.0), glass);
    desc.add_object(
        Cylinder::new(
            Vec3::new(1.2, 0.0, 0.5),
            Vec3::new(1.2, 1.6, 0.5),
            0.5,
            true,
        ),
        gold,
    );
    desc.lights
        .push(Light::point(Vec3::new(-4.0, 6.0, -5.0), Color::ONE));

    let scene = Scene::build(desc)?;
    let out = render(&scene, &RenderOptions::default());
    let centre = out.image.get(200, 150);
    println!(
        "rendered {} rays in {:.3} s; centre pixel (linear RGB) = {:.3} {:.3} {:.3}",
        out.stats.total_rays(),
        out.elapsed.as_secs_f64(),
        centre.x,
        centre.y,
        centre.z
    );
    write_image("library.png".as_ref(), &out.image)?;
    println!("wrote library.png");

    // Scene files load into the same plain description.
    let text = "[camera]\nposition = [0, 0, -4]\nlook_at = [0, 0, 0]\n\
                [[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n";
    let desc = parse_scene(text, "inline.toml".as_ref())?;
    println!("parsed a scene with {} object(s)", desc.objects.len());
    Ok(())
}
