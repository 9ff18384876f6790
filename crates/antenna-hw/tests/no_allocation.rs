//! A step of the twin allocates nothing, in free motion and in contact.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use common::*;

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn steps_do_not_allocate() {
    let mut c = quiet_config();
    c.contact.friction_coefficient = 0.3;
    c.sensors.force_torque.noise_enabled = true;
    c.sensors.force_torque.band_noise_std_nm = 0.001;
    c.objects
        .push(antenna_core::config::ObjectConfig::Cylinder {
            base_m: [0.6, 0.1, -0.3],
            axis: [0.0, 0.0, 1.0],
            radius_m: 0.02,
            length_m: 0.6,
        });
    for mut t in [plant(c.clone()), modal(c)] {
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        let mut touched = false;
        for k in 0..1500 {
            t.step_voltage([if k < 400 { 0.9 } else { 0.0 }, 0.0])
                .unwrap();
            touched |= t.truth().contact.active;
        }
        // Imposed motion into a lasting contact: whole-tick steps, backups and restores.
        let start = t.truth().theta_rad;
        for k in 1..=1500 {
            let s = (k as f64 / 1000.0).min(1.0);
            // From wherever the voltages left it to 0.16 rad: about 2 cm into the cylinder's side.
            let theta = start[0] + (0.16 - start[0]) * s * s * (3.0 - 2.0 * s);
            t.step_prescribed(antenna_hw::PrescribedMotion {
                theta_rad: [theta, 0.0],
                ..Default::default()
            })
            .unwrap();
            touched |= t.truth().contact.active;
        }
        let after = ALLOCATIONS.load(Ordering::SeqCst);
        assert!(touched, "the run must include contact");
        assert_eq!(after - before, 0, "allocations during steps");
    }
}
