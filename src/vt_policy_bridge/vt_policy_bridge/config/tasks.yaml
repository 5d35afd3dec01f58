# The paper's real-world tasks (Appendix F): rollout step budget, action scale, and the
# sub-stages the operator scores. Prompts are defaults; StartEpisode.prompt overrides them.
lift:
  title: Lift
  step_budget: 150
  action_scale: 0.8
  stages: [pick]
  prompt: pick up the cube
transfer_tube:
  title: Transfer Tube
  step_budget: 400
  action_scale: 0.4
  stages: [pick, insert]
  prompt: pick up the test tube and insert it into the slot
put_mug_in_dishwasher:
  title: Put Mug in Dishwasher
  step_budget: 600
  action_scale: 0.8
  stages: [pull, pick, place]
  prompt: pull out the dishwasher rack, pick up the mug and place it in the rack
plug_charger:
  title: Plug Charger
  step_budget: 600
  action_scale: 0.6
  stages: [pick, insert]
  prompt: pick up the charger and plug it into the outlet
