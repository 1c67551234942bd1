# configs/dgnav.yaml (the plain recipe) with the planner of experiments/configs/dgnav_relabel_aug20_small.yaml
# (hidden 128; 2 graph, 1 text and 1 panorama layers): whether the smaller planner alone reads the words more.
#   dgnav train --profile quick --config experiments/configs/dgnav_small.yaml --workers 2 [--seed S]
name: dgnav_small
planner: {preset: dgnav, hidden: 128, graph_layers: 2, text_layers: 1, pano_layers: 1}
