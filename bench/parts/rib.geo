// A lightened rib: three pockets leave webs 1.2 S wide and flanges 1.0 S thick, pocket
// corners rounded at 0.6 S; one pocket carries a boss with a hole near its edge.
SetFactory("OpenCASCADE");
Rectangle(1) = {0, 0, 0, 3.2, 1.0};
Rectangle(2) = {0.1, 0.1, 0, 0.9, 0.8, 0.06};
Rectangle(3) = {1.12, 0.1, 0, 0.96, 0.8, 0.06};
Rectangle(4) = {2.2, 0.1, 0, 0.9, 0.8, 0.06};
BooleanDifference{ Surface{1}; Delete; }{ Surface{2:4}; Delete; }
Disk(5) = {1.6, 0.5, 0, 0.2};
BooleanUnion{ Surface{1}; Delete; }{ Surface{5}; Delete; }
Disk(6) = {1.6, 0.5, 0, 0.1};
BooleanDifference{ Surface{1}; Delete; }{ Surface{6}; Delete; }
