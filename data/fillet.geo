// Airfoil-to-platform fillet cross-section (after the paper's Fig. 2): a narrow blade region
// standing on a platform, joined by two fillet arcs. A hard area to quad-mesh well: the element
// count across the blade tends to collapse from three to one. Units: mm; nominal size 0.25.
// Pure built-in-kernel modelling: no commands with effects outside the model.
r = 0.8;    // fillet radius
w = 0.5;    // half blade width
h = 4.0;    // blade top
t = 0.8;    // platform thickness
L = 3.0;    // platform half width
lc = 0.5;   // characteristic length at the points

Point(1) = {-L, 0, 0, lc};
Point(2) = { L, 0, 0, lc};
Point(3) = { L, t, 0, lc};
Point(4) = { w + r, t, 0, lc};
Point(5) = { w + r, t + r, 0, lc};   // right fillet centre
Point(6) = { w, t + r, 0, lc};
Point(7) = { w, h, 0, lc};
Point(8) = {-w, h, 0, lc};
Point(9) = {-w, t + r, 0, lc};
Point(10) = {-w - r, t + r, 0, lc};  // left fillet centre
Point(11) = {-w - r, t, 0, lc};
Point(12) = {-L, t, 0, lc};

Line(1) = {1, 2};
Line(2) = {2, 3};
Line(3) = {3, 4};
Circle(4) = {4, 5, 6};
Line(5) = {6, 7};
Line(6) = {7, 8};
Line(7) = {8, 9};
Circle(8) = {9, 10, 11};
Line(9) = {11, 12};
Line(10) = {12, 1};

Curve Loop(1) = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
Plane Surface(1) = {1};

Physical Curve("platform_bottom") = {1};
Physical Curve("blade_left") = {7};
Physical Curve("blade_right") = {5};
Physical Curve("blade_tip") = {6};
Physical Curve("fillets") = {4, 8};
Physical Surface("fillet_area") = {1};

Mesh.RecombineAll = 1;
