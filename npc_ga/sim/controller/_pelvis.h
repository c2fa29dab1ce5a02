/* The pelvis's orientation from its rotation vector, for the controller's kernels. */
#ifndef NPC_GA_PELVIS_H
#define NPC_GA_PELVIS_H

#include <math.h>

/* The entries of the pelvis's rotation matrix that the kernels use, from its rotation
 * vector q[0:3] (Rodrigues): test/sim/kernel_reference.py's pelvis_rotation. */
typedef struct {
    double r00, r10, r02, r12, r20, r21, r22;
} PelvisRotation;

static inline PelvisRotation pelvis_rotation(const double *q) {
    PelvisRotation r;
    double rx = q[0], ry = q[1], rz = q[2];
    double th = sqrt(rx * rx + ry * ry + rz * rz);
    if (th > 1e-12) {
        double kx = rx / th, ky = ry / th, kz = rz / th;
        double c = cos(th), s = sin(th);
        double C = 1.0 - c;
        r.r00 = c + kx * kx * C;
        r.r10 = ky * kx * C + kz * s;
        r.r02 = kx * kz * C + ky * s;
        r.r12 = ky * kz * C - kx * s;
        r.r20 = kz * kx * C - ky * s;
        r.r21 = kz * ky * C + kx * s;
        r.r22 = c + kz * kz * C;
    } else {
        r.r00 = 1.0, r.r10 = 0.0, r.r02 = 0.0, r.r12 = 0.0, r.r20 = 0.0, r.r21 = 0.0, r.r22 = 1.0;
    }
    return r;
}

/* The heading frame: the pelvis's yaw, its cosine and sine, and the pelvis's pitch
 * and roll in that frame. */
typedef struct {
    double yaw, cy, sy, pitch, roll;
} Heading;

static inline Heading pelvis_heading(const double *q) {
    PelvisRotation r = pelvis_rotation(q);
    Heading h;
    h.yaw = atan2(r.r10, r.r00);
    h.cy = cos(h.yaw), h.sy = sin(h.yaw);
    h.pitch = atan2(h.cy * r.r02 + h.sy * r.r12, r.r22);
    h.roll = atan2(h.sy * r.r02 - h.cy * r.r12, r.r22);
    return h;
}

#endif
