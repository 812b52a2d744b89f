// test_msh: a plate meshed with triangles; its surface is in two physical groups (MSH 2.2 then
// writes every triangle twice) and two of its curves in a third, so line elements are present.
lc = 0.3;
Point(1) = {0, 0, 0, lc};
Point(2) = {2, 0, 0, lc};
Point(3) = {2, 1, 0, lc};
Point(4) = {0, 1, 0, lc};
Line(1) = {1, 2};
Line(2) = {2, 3};
Line(3) = {3, 4};
Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Physical Point("corner", 5) = {1};
Physical Curve("bottom and right", 3) = {1, 2};
Physical Surface("plate", 1) = {1};
Physical Surface("steel", 2) = {1};
