// An L-shaped section whose concave quarter fillet (radius 0.3) is forced to a single mesh
// edge: the hard case of the feature resolution term. Its chord turns 45 degrees against the
// platform and the wall, as a chamfer would; only the CAD curve says it spans 90 degrees.
Point(1) = {0, 0, 0};
Point(2) = {3, 0, 0};
Point(3) = {3, 1, 0};
Point(4) = {2, 1, 0};
Point(5) = {2, 1.3, 0};  // fillet centre
Point(6) = {1.7, 1.3, 0};
Point(7) = {1.7, 3, 0};
Point(8) = {0, 3, 0};
Line(1) = {1, 2};
Line(2) = {2, 3};
Line(3) = {3, 4};
Circle(4) = {4, 5, 6};
Line(5) = {6, 7};
Line(6) = {7, 8};
Line(7) = {8, 1};
Curve Loop(1) = {1, 2, 3, 4, 5, 6, 7};
Plane Surface(1) = {1};
Transfinite Curve{4} = 2;
Physical Surface("section", 1) = {1};
Physical Curve("fillet", 2) = {4};
