//! The viewer's settings panel: the scene, the method and its parameters, the medium, the light, the
//! exposure, the debug views and the per-pass GPU times.

use vrsm::debug_views::DebugView;
use vrsm::scene::{Light, Scene};
use vrsm::{Choice, Method, RenderSettings, SegmentShape, SegmentStorage};

/// What the settings panel edits; applied after the frame's UI has run.
pub(crate) struct PanelEdit {
    pub(crate) settings: RenderSettings,
    pub(crate) scene: Scene,
    pub(crate) exposure: f32,
    pub(crate) view: Option<DebugView>,
    pub(crate) show_help: bool,
    pub(crate) selected_light: usize,
    /// The built-in scene picked in the panel (the viewer loads it after the frame).
    pub(crate) scene_name: Option<&'static str>,
}

/// What the settings panel shows.
pub(crate) struct PanelInfo {
    pub(crate) summary: String,
    pub(crate) timings: Vec<(String, f64)>,
    pub(crate) frame_ms: f64,
    /// The last whole-frame time of the radial and the traditional method.
    pub(crate) totals: [Option<f64>; 2],
    pub(crate) status: String,
    /// The built-in scenes the panel offers.
    pub(crate) scenes: &'static [&'static str],
}

/// The settings panel: method and its parameters, the medium, the light, exposure, view, timings.
pub(crate) fn settings_panel(ui: &mut egui::Ui, edit: &mut PanelEdit, info: &PanelInfo) {
    let (settings, scene) = (&mut edit.settings, &mut edit.scene);
    ui.heading("vrsm");
    ui.label(&info.summary);
    ui.horizontal_wrapped(|ui| {
        ui.label("scene");
        for name in info.scenes {
            ui.selectable_value(&mut edit.scene_name, Some(*name), *name);
        }
    });
    ui.separator();
    ui.horizontal(|ui| {
        for method in Method::gpu_methods() {
            ui.selectable_value(&mut settings.method, method, method.name());
        }
    });
    if settings.method == Method::EpipolarSampling {
        let max_step = vrsm::settings::MAX_EPIPOLAR_STEP;
        ui.add(egui::Slider::new(&mut settings.epipolar_samples, 16..=4096).logarithmic(true).text("samples per line"));
        ui.add(egui::Slider::new(&mut settings.epipolar_step, 1..=max_step).text("walk every"));
        ui.add(
            egui::Slider::new(&mut settings.epipolar_depth_threshold, 0.001..=0.5)
                .logarithmic(true)
                .text("depth break"),
        );
        ui.add(egui::Slider::new(&mut settings.epipolar_bend_threshold, 0.001..=0.5).logarithmic(true).text("bend"));
        settings.epipolar_step = settings.epipolar_step.min(settings.epipolar_samples);
    }
    if settings.method == Method::Froxel {
        let [columns, rows, slices] = &mut settings.froxel_grid;
        ui.add(egui::Slider::new(columns, 8..=640).logarithmic(true).text("froxel tiles across"));
        ui.add(egui::Slider::new(rows, 8..=360).logarithmic(true).text("froxel tiles down"));
        ui.add(egui::Slider::new(slices, 8..=256).logarithmic(true).text("froxel slices"));
        // Within the grid's limit of cells: fewer slices where the tiles are many.
        let most = vrsm::froxel::MAX_FROXEL_CELLS / (*columns as u64 * *rows as u64);
        *slices = (*slices).min(most as u32).max(1);
    }
    // The jittered march is meant for a few steps.
    ui.add(egui::Slider::new(&mut settings.steps, 4..=2048).logarithmic(true).text("steps"));
    ui.add(egui::Slider::new(&mut settings.spokes, 64..=16384).logarithmic(true).text("spokes"));
    ui.horizontal(|ui| {
        ui.label("segments");
        for shape in SegmentShape::ALL {
            ui.selectable_value(&mut settings.segment_shape, *shape, shape.name());
        }
    });
    ui.horizontal(|ui| {
        ui.label("storage");
        for storage in SegmentStorage::ALL {
            ui.selectable_value(&mut settings.segment_storage, *storage, storage.name());
        }
    });
    if settings.segment_storage == SegmentStorage::Fixed {
        ui.add(egui::Slider::new(&mut settings.max_segments, 4..=256).logarithmic(true).text("max segments"));
    }
    ui.add(egui::Slider::new(&mut settings.shadow_map, 128..=4096).logarithmic(true).text("shadow map"));
    ui.separator();
    ui.label("medium");
    // Like the intensity below: the slider sets the largest channel and keeps a coloured medium's ratios.
    for (coefficient, label) in [(&mut scene.medium.sigma_s, "σ_s"), (&mut scene.medium.sigma_a, "σ_a")] {
        let mut largest = coefficient.max_element();
        if ui.add(egui::Slider::new(&mut largest, 0.0..=0.5).text(label)).changed() {
            let old = coefficient.max_element();
            *coefficient = if old > 0.0 { *coefficient * (largest / old) } else { glam::Vec3::splat(largest) };
        }
    }
    ui.add(egui::Slider::new(&mut scene.medium.g, -0.9..=0.9).text("g"));
    // Several lights: the one the sliders below (and L + drag) move.
    if scene.lights.len() > 1 {
        ui.horizontal_wrapped(|ui| {
            ui.label("light");
            for k in 0..scene.lights.len() {
                ui.selectable_value(&mut edit.selected_light, k, format!("{k}"));
            }
        });
    } else {
        ui.label("light");
    }
    let selected = edit.selected_light.min(scene.lights.len() - 1);
    let light = &mut scene.lights[selected];
    // The emission in the kind's unit: a spot light's intensity, the sun's irradiance.
    let unit = light.kind().emission_name();
    let mut emission = light.emission().max_element();
    if ui.add(egui::Slider::new(&mut emission, 0.0..=5000.0).logarithmic(true).text(unit)).changed() {
        let old = light.emission().max_element().max(1e-6);
        *light.emission_mut() *= emission / old;
    }
    match light {
        Light::Directional(sun) => {
            // The sun's elevation and azimuth; the box keeps its centre (target) and depth.
            let direction = (sun.pose.target - sun.pose.position).normalize();
            let (mut elevation, mut azimuth): (f32, f32) =
                ((-direction.y).asin().to_degrees(), direction.z.atan2(direction.x).to_degrees());
            let changed = ui.add(egui::Slider::new(&mut elevation, 1.0..=89.0).text("sun elevation°")).changed()
                | ui.add(egui::Slider::new(&mut azimuth, -180.0..=180.0).text("sun azimuth°")).changed();
            if changed {
                let (e, a) = (elevation.to_radians(), azimuth.to_radians());
                let direction = glam::Vec3::new(e.cos() * a.cos(), -e.sin(), e.cos() * a.sin());
                sun.pose.position = sun.pose.target - direction * (0.5 * sun.depth);
            }
        }
        Light::Spot(spot) => {
            ui.add(egui::Slider::new(&mut spot.fov_y_deg, 5.0..=120.0).text("light fov"));
            // The spot cone: off, or outer and inner half-angles (inner at most outer, both below 90°).
            let mut has_cone = spot.cone.is_some();
            if ui.checkbox(&mut has_cone, "spot cone").changed() {
                spot.cone = has_cone.then_some(vrsm::scene::SpotCone { inner_deg: 10.0, outer_deg: 18.0 });
            }
            if let Some(cone) = &mut spot.cone {
                ui.add(egui::Slider::new(&mut cone.outer_deg, 1.0..=89.0).text("cone outer°"));
                ui.add(egui::Slider::new(&mut cone.inner_deg, 0.5..=89.0).text("cone inner°"));
                cone.inner_deg = cone.inner_deg.min(cone.outer_deg);
            }
            for (axis, name) in ["x", "y", "z"].iter().enumerate() {
                ui.add(egui::Slider::new(&mut spot.pose.position[axis], -20.0..=20.0).text(format!("light {name}")));
            }
        }
    }
    finish_panel(ui, edit, info);
}

/// The panel below the light's controls: exposure, debug views, timings and status.
fn finish_panel(ui: &mut egui::Ui, edit: &mut PanelEdit, info: &PanelInfo) {
    ui.add(egui::Slider::new(&mut edit.exposure, -6.0..=6.0).text("exposure (stops)"));
    ui.separator();
    ui.label("view");
    ui.horizontal_wrapped(|ui| {
        ui.selectable_value(&mut edit.view, None, "scene");
        for v in DebugView::ALL {
            ui.selectable_value(&mut edit.view, Some(*v), v.name());
        }
    });
    ui.separator();
    ui.label(format!("frame {:.1} ms", info.frame_ms));
    for (name, ms) in &info.timings {
        ui.monospace(format!("{name:<18}{ms:9.3} ms"));
    }
    if let [Some(radial), Some(trad)] = info.totals {
        ui.label(format!("traditional / radial: {:.2}x", trad / radial));
    }
    if !info.status.is_empty() {
        ui.colored_label(egui::Color32::LIGHT_RED, &info.status);
    }
    ui.checkbox(&mut edit.show_help, "help (F1)");
}
