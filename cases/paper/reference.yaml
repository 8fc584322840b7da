# The paper's published results, transcribed exactly (Wang et al., Aerospace 2023, 10, 26).
# Table 3: minimum constant driving torque per axis (N*m) for deployment within 1 s, and the
# deployment time (s), per mode and airspeed (m/s). `text` gives the values of section 3.1 where
# they differ from the table, with a note. Parsing of the extracted table is explained in
# docs/paper-model.md section 8.
source: "Wang G. et al., Deployment Modes and Aerodynamic Analysis of UAV Orthogonal Biaxial Folding Wing, Aerospace 2023, 10(1), 26, Table 3 and sections 3.1-3.2"
table3:
  - {mode: synchronous, airspeed: 10, deploy_time: 1.0, T1: 14, T2: 14}
  - {mode: synchronous, airspeed: 20, deploy_time: 1.0, T1: 10, T2: 8}
  - {mode: synchronous, airspeed: 30, deploy_time: 0.85, T1: 12, T2: 2,
     text: {T1: 14, T2: 2},
     note: "Table T1 = 12, text (Fig. 14) 14 N*m. 0.85 s appears only in the table: lower torques did not deploy at all, so this is not a 1-s minimum."}
  - {mode: synchronous, airspeed: 40, deploy_time: 0.63, T1: 18, T2: 2,
     note: "0.63 s: lower torques did not deploy at all (text), so this is not a 1-s minimum. Section 3.2 computes 0.45 s with Eq. (10)."}
  - {mode: synchronous, airspeed: 50, deploy_time: null, T1: null, T2: null,
     note: "The paper: the folding wing cannot be deployed in synchronous mode at 50 m/s."}
  - {mode: nonfixed-first, airspeed: 10, deploy_time: 1.0, T1: 26, T2: 20,
     text: {T1: 18, T2: 30},
     note: "Table 26/20, text (Fig. 16) 18/30 N*m: both values differ. The 46 % claim of section 3.1 uses the table's 26."}
  - {mode: nonfixed-first, airspeed: 20, deploy_time: 1.0, T1: 16, T2: 22}
  - {mode: nonfixed-first, airspeed: 30, deploy_time: 1.0, T1: 15, T2: 15}
  - {mode: nonfixed-first, airspeed: 40, deploy_time: 1.0, T1: 15, T2: 8}
  - {mode: nonfixed-first, airspeed: 50, deploy_time: 1.0, T1: 13, T2: 5}
  - {mode: fixed-first, airspeed: 10, deploy_time: 1.0, T1: 25, T2: 25}
  - {mode: fixed-first, airspeed: 20, deploy_time: 1.0, T1: 25, T2: 20}
  - {mode: fixed-first, airspeed: 30, deploy_time: 1.0, T1: 24, T2: 15,
     text: {T1: 25, T2: 15},
     note: "Table T1 = 24, text (Fig. 23) 25 N*m."}
  - {mode: fixed-first, airspeed: 40, deploy_time: 1.0, T1: 15, T2: 8,
     text: {T1: 18, T2: 20},
     note: "The table repeats the nonfixed-first values 15/8; the text (Fig. 24) gives 18/20 N*m."}
  - {mode: fixed-first, airspeed: 50, deploy_time: 1.0, T1: 20, T2: 5}
# Fig. 26 (section 3.2): deployment times at 40 m/s, the paper's Eqs. (10)/(13) integrated with
# the CFD moments ("calculated") against the Fluent run ("simulated").
fig26:
  - {mode: synchronous, airspeed: 40, calculated: 0.45, simulated: 0.63}
  - {mode: nonfixed-first, airspeed: 40, calculated: 0.98, simulated: 1.00}
claims:
  - "Below 40 m/s the synchronous maximum torque is 46 % smaller than stepwise (holds only at 10 m/s with the table's 26 N*m)."
  - "At 40 m/s the nonfixed-first maximum torque is 16 % smaller than synchronous (1 - 15/18)."
  - "At 50 m/s synchronous cannot deploy; nonfixed-first is 35 % smaller than fixed-first (1 - 13/20)."
