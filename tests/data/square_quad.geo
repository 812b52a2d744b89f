// Unit square, structured transfinite 10 x 10 quadrangles: every element is a perfect square,
// so the metric's shape terms are exactly zero and the node counts are known by hand
// (121 nodes, 81 interior nodes shared by four quads, 36 boundary nodes shared by two).
Point(1) = {0, 0, 0};
Point(2) = {1, 0, 0};
Point(3) = {1, 1, 0};
Point(4) = {0, 1, 0};
Line(1) = {1, 2};
Line(2) = {2, 3};
Line(3) = {3, 4};
Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Transfinite Curve{1, 2, 3, 4} = 11;
Transfinite Surface{1};
Recombine Surface{1};
Physical Surface("plate", 7) = {1};
