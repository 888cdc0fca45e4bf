//! Newell's teapot: 32 bicubic Bezier patches tessellated with analytic normals.
