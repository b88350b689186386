# MLflow. uri null: $MLFLOW_TRACKING_URI if set, else sqlite:///mlflow.db at the repo root.
uri: null
experiment: heatfleet
