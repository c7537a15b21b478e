//! Ray throughput on the seed scene: closest-hit primary and reflection rays and any-hit shadow
//! rays (against the whole scene, and against the light's occluder set as the renderer traces
//! them), for both intersectors, on one thread (`seed_scene/*`) and on a 2-thread rayon pool
//! (`seed_scene_2threads/*`, the 2-core figure the performance targets are stated for).
//! `*_packets`: the same rays eight at a time as ray packets (`Bvh::closest8`/`any_hit8`), in
//! the order they were made (every 4th pixel of a row, so a packet spans 32 pixels), which is
//! how the renderer traces its camera and mirror rays (a row's paths together).
//! `seed_scene_fan/*`: penumbra-style shadow segments, 40 per shading point from one origin,
//! through the shared-origin fan (what the renderer does in penumbra) and, for comparison, one by
//! one through the occluder BVH.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use penumbra_core::bvh::Bvh;
use penumbra_core::geometry::ShadingPoint;
use penumbra_core::geometry::fan::{Fan, Segments};
use penumbra_core::geometry::ray8::LANES;
use penumbra_core::geometry::{
    Intersector, ProjectedIntersector, Ray, SHADOW_T_MAX, WatertightIntersector,
};
use penumbra_core::prepared::PreparedScene;
use penumbra_core::render::PinholeCamera;
use penumbra_core::sampling::Rng;
use penumbra_core::scene::{LightMode, seed_scene};
use rayon::prelude::*;
use std::hint::black_box;

struct Rays {
    primary: Vec<Ray>,
    shadow: Vec<Ray>,
    reflection: Vec<Ray>,
}

/// Real rays of the seed scene: camera rays through every 4th pixel, and from their hits the
/// mirror rays and shadow rays toward random points of the area light.
fn rays(accel: &PreparedScene) -> Rays {
    let scene = seed_scene();
    let cam = PinholeCamera::new(&scene.camera, 640, 480);
    let mut r = Rng::new(1);
    let mut out = Rays {
        primary: vec![],
        shadow: vec![],
        reflection: vec![],
    };
    let light = accel.lights.area_tris[0].tri;
    for j in (0..480).step_by(4) {
        for i in (0..640).step_by(4) {
            let ray = cam.pixel_center_ray(i, j);
            out.primary.push(ray);
            if let Some(h) = accel
                .bvh
                .closest::<WatertightIntersector>(&ray, f32::INFINITY)
            {
                let tri = accel.bvh.triangle(h.prim);
                let sp = ShadingPoint::on(tri, h.tri.b1, h.tri.b2, ray.d);
                let rd = ray.d - 2.0 * ray.d.dot(sp.n) * sp.n;
                out.reflection.push(Ray::new(sp.spawn(rd), rd));
                let y = light.point(r.uniform() * 0.5, r.uniform() * 0.5);
                if sp.n.dot(y - sp.p) > 0.0 {
                    let o = sp.spawn(sp.n);
                    out.shadow.push(Ray::new(o, y - o));
                }
            }
        }
    }
    out
}

fn bench_kind<I: Intersector>(c: &mut Criterion, accel: &PreparedScene, rays: &Rays) {
    let closest_packets = |bvh: &Bvh, rs: &[Ray]| {
        rs.chunks(LANES)
            .map(|ch| {
                bvh.closest8::<I>(black_box(ch), f32::INFINITY)
                    .iter()
                    .filter(|h| h.is_some())
                    .count()
            })
            .sum::<usize>()
    };
    let any_hit_packets = |bvh: &Bvh, rs: &[Ray]| {
        rs.chunks(LANES)
            .map(|ch| {
                bvh.any_hit8::<I>(black_box(ch), &[1.0; LANES][..ch.len()])
                    .count_ones()
            })
            .sum::<u32>()
    };
    let mut g = c.benchmark_group(format!("seed_scene/{}", I::NAME));
    g.throughput(Throughput::Elements(rays.primary.len() as u64));
    let closest = |rs: &[Ray]| {
        rs.iter()
            .filter(|r| {
                accel
                    .bvh
                    .closest::<I>(black_box(r), f32::INFINITY)
                    .is_some()
            })
            .count()
    };
    let any_hit = |bvh: &Bvh| {
        rays.shadow
            .iter()
            .filter(|r| bvh.any_hit::<I>(black_box(r), 1.0))
            .count()
    };
    g.bench_function("primary_closest", |b| b.iter(|| closest(&rays.primary)));
    g.bench_function("primary_closest_packets", |b| {
        b.iter(|| closest_packets(&accel.bvh, &rays.primary))
    });
    g.throughput(Throughput::Elements(rays.reflection.len() as u64));
    g.bench_function("reflection_closest", |b| {
        b.iter(|| closest(&rays.reflection))
    });
    g.bench_function("reflection_closest_packets", |b| {
        b.iter(|| closest_packets(&accel.bvh, &rays.reflection))
    });
    g.throughput(Throughput::Elements(rays.shadow.len() as u64));
    g.bench_function("shadow_any_hit", |b| b.iter(|| any_hit(&accel.bvh)));
    g.bench_function("shadow_any_hit_packets", |b| {
        b.iter(|| any_hit_packets(&accel.bvh, &rays.shadow))
    });
    // What the renderer traces: the same rays against the light's occluder set (the seed's
    // room never stands between a point of the room and its light).
    let occ = &occluder_bvh(accel);
    g.bench_function("shadow_any_hit_occluders", |b| b.iter(|| any_hit(occ)));
    g.finish();
}

/// The light's occluder set as a BVH of its own (what the set holds in a small scene).
fn occluder_bvh(accel: &PreparedScene) -> penumbra_core::bvh::Bvh {
    let occ = &accel.area_occluders[0];
    penumbra_core::bvh::Bvh::new(
        occ.prims(&accel.bvh)
            .map(|p| *accel.bvh.triangle(p))
            .collect(),
    )
}

/// The same rays split over a 2-thread pool, in chunks large enough that scheduling is noise.
fn bench_kind_2threads<I: Intersector>(c: &mut Criterion, accel: &PreparedScene, rays: &Rays) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("thread pool");
    let mut g = c.benchmark_group(format!("seed_scene_2threads/{}", I::NAME));
    let closest = |rs: &[Ray]| {
        pool.install(|| {
            rs.par_chunks(1024)
                .map(|ch| {
                    ch.iter()
                        .filter(|r| {
                            accel
                                .bvh
                                .closest::<I>(black_box(r), f32::INFINITY)
                                .is_some()
                        })
                        .count()
                })
                .sum::<usize>()
        })
    };
    let closest_packets = |rs: &[Ray]| {
        pool.install(|| {
            rs.par_chunks(1024)
                .map(|ch| {
                    ch.chunks(LANES)
                        .map(|p| {
                            accel
                                .bvh
                                .closest8::<I>(black_box(p), f32::INFINITY)
                                .iter()
                                .filter(|h| h.is_some())
                                .count()
                        })
                        .sum::<usize>()
                })
                .sum::<usize>()
        })
    };
    g.throughput(Throughput::Elements(rays.primary.len() as u64));
    g.bench_function("primary_closest", |b| b.iter(|| closest(&rays.primary)));
    g.bench_function("primary_closest_packets", |b| {
        b.iter(|| closest_packets(&rays.primary))
    });
    g.throughput(Throughput::Elements(rays.reflection.len() as u64));
    g.bench_function("reflection_closest_packets", |b| {
        b.iter(|| closest_packets(&rays.reflection))
    });
    g.throughput(Throughput::Elements(rays.shadow.len() as u64));
    let any_hit_packets = |bvh: &Bvh| {
        pool.install(|| {
            rays.shadow
                .par_chunks(1024)
                .map(|ch| {
                    ch.chunks(LANES)
                        .map(|p| {
                            bvh.any_hit8::<I>(black_box(p), &[1.0; LANES][..p.len()])
                                .count_ones()
                        })
                        .sum::<u32>()
                })
                .sum::<u32>()
        })
    };
    g.bench_function("shadow_any_hit_packets", |b| {
        b.iter(|| any_hit_packets(&accel.bvh))
    });
    let any_hit = |bvh: &Bvh| {
        pool.install(|| {
            rays.shadow
                .par_chunks(1024)
                .map(|ch| {
                    ch.iter()
                        .filter(|r| bvh.any_hit::<I>(black_box(r), 1.0))
                        .count()
                })
                .sum::<usize>()
        })
    };
    g.bench_function("shadow_any_hit", |b| b.iter(|| any_hit(&accel.bvh)));
    let occ = &occluder_bvh(accel);
    g.bench_function("shadow_any_hit_occluders", |b| b.iter(|| any_hit(occ)));
    g.finish();
}

/// Per shading point (every 4th pixel's first hit): its spawned origin and 40 segments to
/// random points of the area light's first triangle above its horizon.
fn fan_groups(accel: &PreparedScene) -> Vec<(glam::Vec3, Segments)> {
    let scene = seed_scene();
    let cam = PinholeCamera::new(&scene.camera, 640, 480);
    let mut r = Rng::new(2);
    let light = accel.lights.area_tris[0].tri;
    let mut out = Vec::new();
    for j in (0..480).step_by(4) {
        for i in (0..640).step_by(4) {
            let ray = cam.pixel_center_ray(i, j);
            let Some(h) = accel
                .bvh
                .closest::<WatertightIntersector>(&ray, f32::INFINITY)
            else {
                continue;
            };
            let sp = ShadingPoint::on(accel.bvh.triangle(h.prim), h.tri.b1, h.tri.b2, ray.d);
            let o = sp.spawn(sp.n);
            let mut segs = Segments::default();
            for _ in 0..40 {
                let (u, v) = (r.uniform(), r.uniform());
                let (u, v) = if u + v > 1.0 {
                    (1.0 - u, 1.0 - v)
                } else {
                    (u, v)
                };
                let y = light.point(u, v);
                if sp.n.dot(y - o) > 0.0 {
                    segs.push(y - o, SHADOW_T_MAX);
                }
            }
            if !segs.is_empty() {
                out.push((o, segs));
            }
        }
    }
    out
}

fn bench_fan(c: &mut Criterion, accel: &PreparedScene) {
    let groups = fan_groups(accel);
    let total: usize = groups.iter().map(|(_, s)| s.len()).sum();
    let occ = &accel.area_occluders[0];
    let tris: Vec<_> = occ
        .prims(&accel.bvh)
        .map(|p| *accel.bvh.triangle(p))
        .collect();
    let fan_count = |gs: &[(glam::Vec3, Segments)]| {
        let (mut fan, mut blocked) = (Fan::default(), Vec::new());
        let mut n = 0;
        for (o, segs) in gs {
            fan.reset(*o);
            for t in &tris {
                fan.push(t);
            }
            blocked.clear();
            blocked.resize(segs.len(), false);
            fan.occlude(black_box(segs), &mut blocked);
            n += blocked.iter().filter(|b| **b).count();
        }
        n
    };
    let mut g = c.benchmark_group("seed_scene_fan");
    g.throughput(Throughput::Elements(total as u64));
    g.bench_function("penumbra_segments_fan", |b| b.iter(|| fan_count(&groups)));
    g.bench_function("penumbra_segments_occluder_bvh", |b| {
        b.iter(|| {
            groups
                .iter()
                .map(|(o, segs)| {
                    (0..segs.len())
                        .filter(|&k| {
                            let d = glam::Vec3::new(segs.x[k], segs.y[k], segs.z[k]);
                            occ.any_hit::<WatertightIntersector>(
                                &accel.bvh,
                                black_box(&Ray::new(*o, d)),
                                segs.t_max[k],
                            )
                        })
                        .count()
                })
                .sum::<usize>()
        })
    });
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("thread pool");
    g.bench_function("penumbra_segments_fan_2threads", |b| {
        b.iter(|| pool.install(|| groups.par_chunks(64).map(fan_count).sum::<usize>()))
    });
    g.finish();
}

fn benches(c: &mut Criterion) {
    let accel = PreparedScene::new(&seed_scene(), LightMode::Area);
    let rays = rays(&accel);
    bench_kind::<WatertightIntersector>(c, &accel, &rays);
    bench_kind::<ProjectedIntersector>(c, &accel, &rays);
    bench_kind_2threads::<WatertightIntersector>(c, &accel, &rays);
    bench_kind_2threads::<ProjectedIntersector>(c, &accel, &rays);
    bench_fan(c, &accel);
}

criterion_group! {
    name = rays_group;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(2)).warm_up_time(std::time::Duration::from_millis(500));
    targets = benches
}
criterion_main!(rays_group);
