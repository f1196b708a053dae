"""grids.variants (a robust table's model variants per walker), studies.fall_risk (the predicted fall
probability a proposal may carry) and trials.withdrawn (rejected by the server: its preview fell)

Grids built before hold the nominal model only (0 variants). Studies made before get the default limit,
10%: the walk model is the default proposer's now, and with a nominal-only table its cards say that no
candidate meets the limit (a nominal walker is 75% likely to walk until the robot says more), which is true.

Revision ID: 0010
Revises: 0009
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0010"
down_revision = "0009"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("grids") as batch:
        batch.add_column(sa.Column("variants", sa.Integer(), nullable=False, server_default="0"))
    with op.batch_alter_table("studies") as batch:
        batch.add_column(sa.Column("fall_risk", sa.Float(), nullable=False, server_default="0.1"))
    with op.batch_alter_table("trials") as batch:
        batch.add_column(sa.Column("withdrawn", sa.Boolean(), nullable=False, server_default=sa.false()))


def downgrade() -> None:
    with op.batch_alter_table("trials") as batch:
        batch.drop_column("withdrawn")
    with op.batch_alter_table("studies") as batch:
        batch.drop_column("fall_risk")
    with op.batch_alter_table("grids") as batch:
        batch.drop_column("variants")
