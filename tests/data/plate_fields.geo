// A 3 x 2 plate with two holes whose element sizes come from mesh size fields (Distance,
// Threshold, MathEval, Min as the background field) and a finer curve set per entity: the model
// a reused evaluation child must mesh exactly as a fresh one (tests/test_worker_spare.c).
SetFactory("OpenCASCADE");
Rectangle(1) = {0, 0, 0, 3, 2};
Disk(2) = {0.9, 1.0, 0, 0.3};
Disk(3) = {2.1, 0.8, 0, 0.2};
BooleanDifference{ Surface{1}; Delete; }{ Surface{2, 3}; Delete; }
Field[1] = Distance;
Field[1].CurvesList = {5, 6};
Field[1].NumPointsPerCurve = 60;
Field[2] = Threshold;
Field[2].InField = 1;
Field[2].SizeMin = 0.04;
Field[2].SizeMax = 0.25;
Field[2].DistMin = 0.05;
Field[2].DistMax = 0.8;
Field[3] = MathEval;
Field[3].F = "0.08 + 0.05 * x";
Field[4] = Min;
Field[4].FieldsList = {2, 3};
Background Field = 4;
