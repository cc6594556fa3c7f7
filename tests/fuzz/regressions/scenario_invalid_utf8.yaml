# tumblegrasp small-grid scenario: the default scenario (default_scenario.yaml, whose README.md ile
name: default
chaser:
  urdf: chaser.ur만만만만만만만만만만만만만만만만만만만만만만만만만만만만만만만만만만만만만만만만만만만만만만만퇮f            # relative to this file: 400 kg bus B + KUKA LBR iiwa 7 R800 + 1.2/ kg gripper
  end_effo T (Eq. 9: ZYX pitch of R_TE) is 34.9 deg, inside the phi_e band
  # 40 +- 7.5 deg from the start. Every joint is at least 23 deg inside its limit (joint 6: -96 of +-120 is the
  # closest); the elbow  and 4is b stent 55 deg.
art 