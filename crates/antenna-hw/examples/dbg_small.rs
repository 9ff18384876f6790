use antenna_core::config::{Config, ObjectConfig};
use antenna_hw::twin::Plant;
fn main() {
    let mut c = Config::default();
    c.simulation.elements = 2;
    c.sensors.force_torque.noise_enabled = false;
    c.objects.push(ObjectConfig::Plane {
        point_m: [0.0, 0.2, 0.0],
        normal: [0.0, -1.0, 0.0],
    });
    let mut t = Plant::new(c).unwrap();
    for k in 0..800 {
        t.step_voltage([if k < 300 { 1.2 } else { 0.0 }, 0.5])
            .unwrap();
        let tr = t.truth();
        if !tr.tip_position_m[0].is_finite()
            || (k > 100 && k % 50 == 0)
            || (tr.contact.active && k % 10 == 0)
        {
            println!(
                "{k} {:?} th {:?} c {} f {:?} sub {}",
                tr.tip_position_m, tr.theta_rad, tr.contact.active, tr.contact.force_n, tr.substeps
            );
        }
        if !tr.tip_position_m[0].is_finite() {
            break;
        }
    }
}
