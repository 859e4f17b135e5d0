function mpc = case3_matpower
% Three-bus test case for certroa's MATPOWER import (written for the tests; not a published case).
% Bus 1: reference generator; bus 2: PV generator with a load; bus 3: load with a shunt capacitor.
% Branch 1-3 is a transformer (tap 1.02); the lines carry charging.
mpc.version = '2';
mpc.baseMVA = 100;
%% bus data
%	bus_i	type	Pd	Qd	Gs	Bs	area	Vm	Va	baseKV	zone	Vmax	Vmin
mpc.bus = [
	1	3	0	0	0	0	1	1.02	0	230	1	1.1	0.9;
	2	2	20	5	0	0	1	1.01	0	230	1	1.1	0.9;
	3	1	90	30	0	10	1	1	0	230	1	1.1	0.9;
];
%% generator data
%	bus	Pg	Qg	Qmax	Qmin	Vg	mBase	status	Pmax	Pmin
mpc.gen = [
	1	0	0	300	-300	1.02	100	1	250	10;
	2	60	0	300	-300	1.01	100	1	300	10;
];
%% branch data
%	fbus	tbus	r	x	b	rateA	rateB	rateC	ratio	angle	status	angmin	angmax
mpc.branch = [
	1	2	0.01	0.1	0.02	250	250	250	0	0	1	-360	360;
	1	3	0.02	0.2	0	250	250	250	1.02	0	1	-360	360;
	2	3	0.015	0.15	0.03	250	250	250	0	0	1	-360	360;
];
