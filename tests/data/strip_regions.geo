// test_worker_gmsh regions: a narrow strip 4 x 0.3, structured 20 x 3 quads, between the
// physical curves "blade_left" (y = 0) and "blade_right" (y = 0.3); short sides "end_a" and
// "end_b"; the surface is "strip". Three element layers across all along.
Point(1) = {0, 0, 0};
Point(2) = {4, 0, 0};
Point(3) = {4, 0.3, 0};
Point(4) = {0, 0.3, 0};
Line(1) = {1, 2};
Line(2) = {2, 3};
Line(3) = {3, 4};
Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Transfinite Curve{1, 3} = 21;
Transfinite Curve{2, 4} = 4;
Transfinite Surface{1};
Recombine Surface{1};
Physical Surface("strip", 10) = {1};
Physical Curve("blade_left", 1) = {1};
Physical Curve("blade_right", 2) = {3};
Physical Curve("end_a", 3) = {4};
Physical Curve("end_b", 4) = {2};
